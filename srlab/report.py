"""``python -m srlab.report <sweep or run dirs> --out DIR``: the report, a markdown page per
experiment with its tables and plots (:mod:`srlab.tools.report`)."""

from srlab.tools.report import main

if __name__ == "__main__":
    main()

"""The test-time controller, evaluated episodes and their failure attribution, results files,
summaries and the paper's numbers."""

"""Tools for people: task pictures, keyboard teleoperation, tolerance tables, the report."""

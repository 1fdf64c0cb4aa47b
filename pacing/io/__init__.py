"""Reading and writing: problem files, power files, results."""

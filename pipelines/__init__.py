"""Factorial cruise-performance sweeps into validated, partitioned parquet datasets."""

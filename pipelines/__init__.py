"""Factorial cruise-performance sweeps into validated, partitioned parquet datasets."""

import os

# numba's OpenMP threads sleep between kernels instead of spinning: a sweep writes chunk k on a
# second thread while chunk k+1 is solved, and spinning threads took its CPU (≈ 8 % of a
# study's). Read when numba first starts its threads, so set on importing the package; a
# user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

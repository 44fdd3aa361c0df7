"""Sweeps of independent runs (a local process pool or a Dask cluster) and the
calibration of micro-parameters against measured curves."""

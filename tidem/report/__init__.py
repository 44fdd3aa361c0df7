"""Plots, renders and the run report (headless)."""

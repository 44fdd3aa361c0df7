"""Headless renders of spheres as Taichi kernels (no display, no GPU needed) and the
views, animations and VTK files made from a run's snapshots."""

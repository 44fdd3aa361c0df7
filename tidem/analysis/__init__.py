"""Analyses of direct shear snapshots (section 6 of the paper): particle rotation,
Voronoi volumetric strain, contact-force fabric and the shear surface."""

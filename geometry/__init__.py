"""Sample geometry for tidem: sphere clouds now; rock blocks and S-RM samples to come."""

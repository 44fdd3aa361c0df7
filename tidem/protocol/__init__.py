"""Test protocols: the split shear box and the direct shear test."""

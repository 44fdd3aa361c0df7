"""Laboratory data: observed curves, the specimens' stated states, the scatter of repeats."""

"""Cross-checks of tidem against YADE on the same scenes."""

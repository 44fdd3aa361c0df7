"""Files: atomic writes, sphere packing text files, the stamp a result file carries."""

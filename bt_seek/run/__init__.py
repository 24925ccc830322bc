"""Running a tree: the run loop, perception, the observers that watch it (the record, the picture,
Rerun, Groot2) and the run record."""

"""What a plugin must be: the world, sensor and behaviour contracts, the registry that finds plugins
through entry points, and the checkers that hold a plugin to its contract."""

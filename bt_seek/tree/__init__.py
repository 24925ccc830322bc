"""Tree files and the control vocabulary: the control-node table, BehaviorTree.CPP's rules, YAML and XML
tree files, SubTrees, building the py_trees tree, exporting it, and making the plugins a tree file names."""

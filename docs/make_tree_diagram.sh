#!/bin/sh
# Draws docs/img/heat-tree.svg from what `bt-seek show --dot` writes (needs Graphviz's dot).
# tests/test_docs.py checks that docs/img/heat-tree.dot is still what bt-seek writes for trees/heat.yaml.
set -e
cd "$(dirname "$0")/.."
bt-seek show trees/heat.yaml --dot docs/img/heat-tree.dot --force > /dev/null
dot -Tsvg docs/img/heat-tree.dot -o docs/img/heat-tree.svg
echo "wrote docs/img/heat-tree.dot and docs/img/heat-tree.svg"

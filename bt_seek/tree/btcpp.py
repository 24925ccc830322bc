"""BehaviorTree.CPP's rules, in one place: the names of its nodes, its ID and port rules, and how
bt-seek's control nodes map to its tags (both directions derived from :data:`bt_seek.tree.nodes.CONTROL_NODES`).

The XML reader, the exporter, the Groot2 monitor and the subtree checks all ask this module.
"""

from __future__ import annotations

from typing import Any

from .nodes import ALIASES, BY_CLASS, CONTROL_NODES, ControlNode
from ..contracts.registry import Registry

#: the wrapper an export puts around the tree so that BT.CPP sets the parameters on the blackboard:
#: ``<Sequence name="BtSeekParameters"><Script code="a:=1; b:=2.5"/> (the tree) </Sequence>``
PARAMS_WRAPPER = "BtSeekParameters"
#: every node BT.CPP 4.10 registers itself (BehaviorTreeFactory::builtinNodes(), printed from a build of
#: 4.10.0); a tree or plugin of one of these names cannot be exported
BTCPP_REGISTERED = frozenset((
    "AlwaysFailure", "AlwaysSuccess", "AsyncFallback", "AsyncSequence", "Delay", "Fallback", "ForceFailure",
    "ForceSuccess", "IfThenElse", "Inverter", "KeepRunningUntilFailure", "LoopBool", "LoopDouble", "LoopInt",
    "LoopString", "Parallel", "ParallelAll", "Precondition", "ReactiveFallback", "ReactiveSequence", "Repeat",
    "RetryUntilSuccessful", "RunOnce", "Script", "ScriptCondition", "Sequence", "SequenceWithMemory",
    "SetBlackboard", "SkipUnlessUpdated", "Sleep", "SubTree", "Switch2", "Switch3", "Switch4", "Switch5",
    "Switch6", "Timeout", "TryCatch", "UnsetBlackboard", "WaitValueUpdate", "WasEntryUpdated", "WhileDoElse"))
#: BT.CPP tag -> (bt-seek type, the settings the tag fixes, {BT.CPP port: (bt-seek parameter, type, scale)})
BTCPP_READS: dict[str, tuple[str, dict[str, Any], dict[str, tuple[str, type, float]]]] = {
    tag: (node.type, fixed, node.btcpp.ports) for node in CONTROL_NODES.values() for tag, fixed in node.btcpp.tags.items()}


def write_tag(node: ControlNode, settings: dict[str, Any], attrs: dict[str, str]) -> str:
    """The tag an export writes for ``node`` with ``settings`` (moved into ``attrs`` where BT.CPP spells
    them as ports)."""
    return node.btcpp.tag_for(settings, attrs, {p.name: p.default for p in node.params})


def model_kind(node: ControlNode) -> str:
    """The TreeNodesModel element of a control node BT.CPP lacks."""
    return "Decorator" if node.kind == "decorator" else "Control"


def shown_tag(built: Any) -> str | None:
    """The tag a built control node is shown under (Groot2), or None for a behaviour."""
    node = BY_CLASS.get(type(built))
    if node is None:
        return None
    return write_tag(node, node.read(built), {})


def unregistered_tags() -> dict[str, ControlNode]:
    """The tags of bt-seek's control nodes that BT.CPP does not register (an export writes their models)."""
    return {tag: node for node in CONTROL_NODES.values() for tag in node.btcpp.tags if tag not in BTCPP_REGISTERED}


_FORBIDDEN = set(" \t\n\r<>&\"'/\\:*?|.")
_RESERVED_PORTS = {"name", "ID", "_autoremap", "_failureIf", "_successIf", "_skipIf", "_while", "_onSuccess",
                   "_onFailure", "_onHalted", "_post"}


def btcpp_id_problem(name: str) -> str | None:
    """Why ``name`` cannot be a BT.CPP v4 tree or node ID (its xml_parsing.cpp validateModelName), or None."""
    if not name:
        return "it is empty"
    if name in ("Root", "root"):
        return "'Root' is reserved"
    bad = next((c for c in name if (ord(c) < 32 or ord(c) == 127 or c in _FORBIDDEN) and ord(c) < 128), None)
    if bad is not None:
        shown = repr(bad) if bad.isprintable() else f"control character {ord(bad)}"
        return f"it contains {shown} (BT.CPP IDs have no spaces, tabs, < > & \" ' / \\ : * ? | . or control characters)"
    return None


def tree_id_problem(name: str, registry: Registry | None) -> str | None:
    """Why ``name`` cannot be a BT.CPP v4 tree ID: not a model name, or the name of a node BT.CPP or
    bt-seek registers (BT.CPP: 'must not use the name of a registered Node'); or None."""
    why = btcpp_id_problem(name)
    if why is None and (name in BTCPP_REGISTERED or name in CONTROL_NODES or name in ALIASES or (
            registry is not None and name in registry.names("behaviour"))):
        why = "it is the name of a node (BT.CPP: 'must not use the name of a registered Node')"
    return why


def btcpp_port_problem(name: str) -> str | None:
    """Why ``name`` cannot be a BT.CPP v4 port (validatePortName), or None."""
    if not (name[:1].isascii() and name[:1].isalpha()):
        return "BT.CPP port names start with a letter"
    why = btcpp_id_problem(name)
    if why is not None:
        return why
    return "it is a reserved attribute" if name in _RESERVED_PORTS else None

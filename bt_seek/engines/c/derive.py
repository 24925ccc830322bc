"""A behaviour's C form derived from its Python: one source for the reference and the drone.

:func:`derive_cform` reads a :class:`~bt_seek.SeekBehaviour` subclass's own methods (``initialise``,
``update``, ``on_setup`` and the methods and module functions they call, along its classes up to
``SeekBehaviour``) with :mod:`ast` and writes the C the exporter needs (a :class:`~bt_seek.CForm`), each
method and helper as a C function and each module constant by name. It accepts a documented subset of
Python (docs/onboard.md, "A behaviour's C"); a construct outside it is refused with ``FILE:LINE: rule``
(:class:`~bt_seek.errors.NotCompilable`), never translated loosely.

The numbers are the reference's: every Python float is a C ``double`` (a parameter is read from its
``bt_real`` field and widened), the clock is ``(double)t_ns * 1e-9`` as :meth:`bt_seek.SimClock.now`
computes it, ``%`` on floats is Python's (:c:func:`bt_pymod`), ``min``/``max`` pick as Python's do, and a
blackboard value that may be None is a double that is NaN for None. So ``--engine c-double`` gives the
reference's statuses and commands bit for bit, and the float build differs only where a parameter or an
input is rounded to float.
"""

from __future__ import annotations

import ast
import inspect
import math
import os
import re
import textwrap
from dataclasses import dataclass, field
from typing import Any, Callable

from ...errors import NotCompilable
from ...contracts.cform import CForm

#: The types of the derived C. A float is a ``bt_real`` (float on the drone, double in the double build) but where
#: the reference's numbers need a double: the clock, the random draws and the signal's mean (``_DOUBLE``). A float
#: constant (``_LIT``) takes the type of what it meets, as C folds it at compile time.
_DOUBLE, _REAL, _LIT, _INT, _BOOL, _STATUS = "double", "real", "lit", "int", "bool", "status"
#: A range beam's name or None (``BT_BEAM_*``, -1 for None), the range beams themselves (``c->in->ranges``, a reading
#: NaN for None), None before it meets a type, and a function's tuple of results.
_BEAM, _RANGES, _NONE, _TUPLE, _POSE_T = "beam", "ranges", "none", "tuple", "pose"
_CTYPE = {_DOUBLE: "double", _REAL: "bt_real", _LIT: "bt_real", _INT: "int32_t", _BOOL: "uint8_t", _STATUS: "int8_t",
          _BEAM: "int32_t", _RANGES: "const bt_real *"}
_NUMBERS = (_DOUBLE, _REAL, _LIT, _INT)
_ANNOT = {"float": _REAL, "float | None": _REAL, "int": _INT, "bool": _BOOL, "Status": _STATUS, "str": _BEAM, "str | None": _BEAM,
          "dict[str, float | None]": _RANGES, "Mapping[str, float | None]": _RANGES,
          "np.ndarray": _DOUBLE, "numpy.ndarray": _DOUBLE}
#: An array's elements, one at a time: a numpy expression over arrays is a loop in C, its value ``v:<element type>``
#: (the element's C, written with the loop's index ``bt_k``). Consecutive array statements fuse into one loop.
_V = "v:"
#: numpy's elementwise functions, as C's double functions (a numpy array's elements are doubles).
_NP_FN = {"sqrt": 1, "exp": 1, "log": 1, "log10": 1, "sin": 1, "cos": 1, "tan": 1, "arctan": 1, "tanh": 1,
          "floor": 1, "ceil": 1, "fabs": 1, "abs": 1, "arctan2": 2, "hypot": 2}
_NP_C = {"arctan": "atan", "arctan2": "atan2", "abs": "fabs"}
_REDUCE = {"np.argmin": ("<", True), "np.argmax": (">", True), "np.min": ("<", False), "np.max": (">", False),
           "np.amin": ("<", False), "np.amax": (">", False)}
#: The most elements a declared array may have.
MAX_ARRAY = 65536
_STATUS_C = {"SUCCESS": "BT_SUCCESS", "FAILURE": "BT_FAILURE", "RUNNING": "BT_RUNNING", "INVALID": "BT_INVALID"}
#: Perception and decision keys, as C: (expression, type, may be None).
_PERCEPTION = {
    "signal": ("c->pc->signal", _REAL), "signal_filtered": ("c->pc->filtered", _DOUBLE),
    "signal_filtered_min": ("c->pc->filtered_min", _DOUBLE),
    "signal_filtered_first": ("c->pc->filtered_first", _DOUBLE),
    "signal_prev": ("c->pc->signal_prev", _DOUBLE), "declared": ("c->pc->declared", _BOOL),
    "flying": ("c->in->flying", _BOOL), "landed": ("c->in->landed", _BOOL),
    "battery": ("c->in->battery", _REAL), "t": ("((double)c->in->t_ns * 1e-9)", _DOUBLE),
    # the count of finite readings less one (-1 before the first): the reference counts a non-finite one too (None to
    # the tree), which a behaviour that samples each reading skips either way
    "signal_seq": ("(c->pc->readings - 1)", _INT),
}
_WRITABLE = {"signal_prev", "declared"}
_POSE = {"x": "c->in->x", "y": "c->in->y", "z": "c->in->z", "yaw": "c->in->yaw"}
#: math's functions, as the double functions themselves ((sin)(x): not <tgmath.h>'s macros).
_MATH_FN = {name: 1 for name in ("sin", "cos", "tan", "asin", "acos", "atan", "sqrt", "exp", "log", "floor", "ceil",
                                 "fabs", "tanh", "log10")}
_MATH_FN.update({"atan2": 2, "hypot": 2, "copysign": 2, "fmod": 2, "pow": 2})
_MATHS = frozenset(f"math.{name}" for name in (*_MATH_FN, "radians", "degrees"))
_MATH_CONST = {"pi": "BT_PI", "inf": "((double)INFINITY)", "e": repr(math.e), "tau": "(2.0 * BT_PI)"}
_COMMANDS = {"set_velocity": ("bt_cmd_velocity", 3), "stop": ("bt_cmd_stop", 0), "take_off": ("bt_cmd_take_off", 2),
             "land": ("bt_cmd_land", 1)}
_BINOP = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_CMPOP = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
#: The range beams by name, as the C numbers them (BT_BEAM_*).
_BEAMS = ("front", "back", "left", "right", "up")
#: The most iterations a ``for ... in range(N)`` may have (N a constant).
MAX_LOOP = 4096


@dataclass
class _Fn:
    """A Python function being translated: where it is, and its locals."""

    node: ast.FunctionDef
    file: str
    line0: int
    owner: type | None  # the class that defines it (a method), None for a module function
    globals: dict[str, Any]
    c_name: str
    args: dict[str, str] = field(default_factory=dict)
    locals: dict[str, str] = field(default_factory=dict)
    returns: str | None = None
    defaults: dict[str, ast.expr] = field(default_factory=dict)
    order: list[str] = field(default_factory=list)
    shown: str = ""  # the file as the C's comments name it
    seen_returns: str | None = None  # the join of its return expressions' types
    aliases: dict[str, tuple[str, str]] = field(default_factory=dict)  # names for the range beams
    results: list[str] | None = None  # a function returning a tuple: its results' types
    numpy: bool = False  # a numpy function (np.ndarray in its annotations): applied to an array's elements one by one
    vec_live: set[str] = field(default_factory=set)  # array locals of the loop being fused
    vec_dead: set[str] = field(default_factory=set)  # array locals of a loop already closed

    def where(self, node: ast.AST) -> str:
        return f"{self.file}:{self.line0 + getattr(node, 'lineno', 1) - 1}"


@dataclass
class _Group:
    """Consecutive array statements, fused into one loop over their elements (``bt_k``)."""

    lens: list[str] = field(default_factory=list)  # the lengths of the arrays they read and write (C)
    pre: list[str] = field(default_factory=list)  # C before the loop (a reduction's start)
    body: list[str] = field(default_factory=list)
    post: list[str] = field(default_factory=list)  # C after it (an array's new length, a reduction's result)
    names: set[str] = field(default_factory=set)  # the array locals they make
    results: set[str] = field(default_factory=set)  # the locals their reductions give (known after the loop)
    vector: bool = False


def _source(fn: Callable[..., Any], owner: type | None, c_name: str) -> _Fn:
    fn = inspect.unwrap(fn)
    try:
        lines, line0 = inspect.getsourcelines(fn)
        file = inspect.getsourcefile(fn) or "?"
    except (OSError, TypeError) as exc:
        raise NotCompilable(f"{getattr(fn, '__qualname__', fn)}: its source cannot be read ({exc}), so no C is derived "
                            "from it") from None
    tree = ast.parse(textwrap.dedent("".join(lines)))
    node = tree.body[0]
    assert isinstance(node, ast.FunctionDef)
    rel = os.path.relpath(file)
    rel = file if rel.startswith("..") else rel
    return _Fn(node, rel, line0, owner, fn.__globals__, c_name, shown=_module_path(fn, file))


def _module_path(fn: Callable[..., Any], file: str) -> str:
    """The file as its package names it (``my_plugin/motion.py``), for the C's comments: the same text
    wherever the export runs from (the C is cached by its text)."""
    parts = fn.__module__.split(".")
    return "/".join([*parts[:-1], os.path.basename(file)])


class _Deriver:
    """Derives one behaviour's C form."""

    def __init__(self, cls: type) -> None:
        from ...contracts.behaviour import SeekBehaviour

        self.name = cls.__name__
        self.mro = [k for k in cls.__mro__ if issubclass(k, SeekBehaviour) and k is not SeekBehaviour]
        self.params = {p.name: p for p in cls.params}
        self.state: dict[str, str] = {}
        self.keys: dict[str, tuple[str, str]] = {}
        self.team_keys: dict[str, None] = {}  # the shared keys it reads from the team (self.heard), in order
        self.reads_team = "team" in tuple(getattr(cls, "reads", ()) or ())
        self.stream: tuple[str, ...] | None = None
        self.rng_attr: str | None = None
        self.functions: dict[str, tuple[str, bool]] = {}  # C name -> (definition, a module function)
        self.active: list[str] = []  # the functions being translated, to refuse recursion
        self.shared: dict[str, str] = {}  # guarded module functions and constants
        self.signatures: dict[str, _Fn] = {}
        self.setup: list[tuple[_Fn, str, ast.expr]] = []  # on_setup's first values of state fields
        self.defaults: dict[str, Any] = {}  # first values the class gives state fields
        self.returns: dict[str, str] = {}  # a float function's C type, learnt from its returns (real or double)
        self.tuples: dict[str, list[str]] = {}  # a tuple-returning function's results' types, learnt likewise
        self.local_types: dict[str, dict[str, str]] = {}  # each function's locals, learnt in the first pass
        self.arrays: dict[str, int] = dict(getattr(cls, "arrays", {}) or {})
        self.doubles = frozenset(getattr(cls, "doubles", ()) or ())
        for attr, cap in self.arrays.items():
            if not (isinstance(attr, str) and attr.startswith("_") and attr.isidentifier() and attr.isascii()
                    and isinstance(cap, int) and not isinstance(cap, bool)
                    and 1 <= cap <= MAX_ARRAY):
                raise NotCompilable(f"{self.name}: arrays = {{{attr!r}: {cap!r}}}: each entry names a state field "
                                    f"(self._name) and the most elements it holds, 1 to {MAX_ARRAY}")
        self.group: _Group | None = None  # the array statement being translated
        self.wide = False  # translating the value of a field in ``doubles``: its arithmetic in double
        self.hints: dict[str, dict[int, str]] = {}  # a function's str arguments given a parameter's choices

    # -- where things are ---------------------------------------------------------------------------
    def method(self, name: str, after: type | None = None) -> tuple[Callable[..., Any], type] | None:
        """The definition of method ``name`` the class uses (or the next after class ``after``, for super())."""
        classes = self.mro if after is None else self.mro[self.mro.index(after) + 1:]
        for k in classes:
            if name in vars(k):
                return vars(k)[name], k
        return None

    def fail(self, fn: _Fn, node: ast.AST, rule: str) -> NotCompilable:
        return NotCompilable(f"{fn.where(node)}: {self.name}: {rule} (docs/onboard.md, \"A behaviour's C\")")

    # -- the form -----------------------------------------------------------------------------------
    def derive(self) -> CForm:
        setup = self.method("on_setup")
        if setup is not None:
            self.read_setup(_source(setup[0], setup[1], ""))
        hooks = {}  # hook -> (its function, its class, its C name)
        for hook in ("initialise", "update"):
            found = self.method(hook)
            if found is not None:
                hooks[hook] = (*found, self.method_call_name(found[1], hook))
        if "update" not in hooks:
            raise NotCompilable(f"{self.name}: it has no update() of its own to derive C from")
        bodies = {hook: c_name for hook, (_, _, c_name) in hooks.items()}
        self.setup_body()  # the types on_setup gives state fields, before the methods read them
        for _ in range(2):  # the second pass knows every state field's type
            self.functions.clear()
            self.signatures.clear()
            for fn, owner, c_name in hooks.values():
                if c_name not in self.signatures:  # (one hook may have called the other)
                    self.translate(fn, owner, c_name)
        setup = self.setup_body()
        helpers = "\n\n".join([*self.shared.values(), *_assemble(self.functions)])
        if not (helpers + setup).isascii():  # comments are made ASCII (_comment): the rest is identifiers
            raise NotCompilable(f"{self.name}: a name in its Python (a local, a field, a function or its module) is "
                                "not ASCII, which a C identifier must be")
        state = " ".join(f"{_ct(t)} s{name}[{self.arrays[name]}]; int32_t s{name}_n;" if name in self.arrays
                         else f"{_ct(t)} s{name};" for name, t in self.state.items())
        init = f"{bodies['initialise']}(c, p, st);" if "initialise" in bodies else ""
        return CForm(self.name, update=f"return {bodies['update']}(c, p, st);", initialise=init, state=state,
                     stream=self.stream, keys=tuple((k, t, i) for k, (t, i) in self.keys.items()), helpers=helpers,
                     setup=setup, team_keys=tuple(self.team_keys))

    def setup_body(self) -> str:
        """The C run once when the tree starts: the class's first values of state fields, then on_setup's."""
        out = []
        for attr, value in self.defaults.items():
            if attr in self.state and value != 0:
                text = _literal(float(value)) if self.state[attr] in (_DOUBLE, _REAL) else str(int(value))
                out.append(f"st->s{attr} = {_as(text, _LIT if self.state[attr] in (_DOUBLE, _REAL) else _INT, self.state[attr])};")
        for fn, attr, st in self.setup:
            value = st.value
            if attr in self.arrays:  # an array's first elements: a loop
                fn.locals.clear()
                lines = self.block(fn, [st], 1)
                code = "\n".join(lines)
                decls = [f"    {_ct(t)} {_local(n)};" for n, t in fn.locals.items()]
                out += ["{", *decls, *lines, "}"]
            else:
                code, t = self.expr(fn, value)
                self.state[attr] = self.field_type(attr, self.state.get(attr), t)
                out.append(f"st->s{attr} = {_as(code, t, self.state[attr])};")
            if "c->" in code or "(c," in code or "st->rng" in code:
                raise self.fail(fn, value, f"self.{attr}: a first value in on_setup is made of numbers and parameters")
        return "\n".join(out)

    def field_type(self, attr: str, have: str | None, t: str) -> str:
        """A state field's type, given a value of type ``t``: the wider; a float in ``doubles`` a double, an array's
        float elements a ``bt_real`` otherwise (a number's: a double where its value is one, the clock's)."""
        t = _settle(_join(have, _el(t)))
        if attr in self.doubles and t in (_REAL, _DOUBLE):
            return _DOUBLE
        return _REAL if attr in self.arrays and t == _DOUBLE else t

    def translate(self, fn: Callable[..., Any], owner: type | None, c_name: str) -> _Fn:
        """Translate one method or module function into :attr:`functions` (its callees first); its signature."""
        source = _source(fn, owner, c_name)
        self.functions[c_name] = (self.function(source), owner is None)
        return source

    def method_call_name(self, owner: type, name: str) -> str:
        return f"bt_d_{self.name}_{owner.__name__}_{name}"

    def read_setup(self, fn: _Fn) -> None:
        """on_setup: only a random stream (``self._rng = self.context.rng("Name", self.name)``) and first values of
        blackboard keys (``self.bb.key = <constant>``)."""
        for st in fn.node.body:
            if _is_docstring(st):
                continue
            if (isinstance(st, ast.Expr) and isinstance(st.value, ast.Call) and not st.value.args
                    and isinstance(st.value.func, ast.Attribute) and st.value.func.attr == "on_setup"
                    and isinstance(st.value.func.value, ast.Call) and _dotted(st.value.func.value.func) == "super"):
                found = self.method("on_setup", after=fn.owner)  # super().on_setup(): the base's first values
                if found is not None and found[1] is not None:
                    self.read_setup(_source(found[0], found[1], ""))
                continue
            if isinstance(st, ast.Assign) and len(st.targets) == 1 and _self_attr(st.targets[0]):
                call = st.value
                if (isinstance(call, ast.Call) and _dotted(call.func) == "self.context.rng" and call.args
                        and all(isinstance(a, ast.Constant) and isinstance(a.value, str) for a in call.args[:-1])
                        and _dotted(call.args[-1]) == "self.name"):
                    self.rng_attr = _self_attr(st.targets[0])
                    self.stream = tuple(a.value for a in call.args[:-1])  # type: ignore[union-attr]
                    continue
            attr = _self_attr(st.targets[0]) if isinstance(st, ast.Assign) and len(st.targets) == 1 else None
            if attr is not None and attr.startswith("_"):
                self.setup.append((fn, attr, st))
                continue
            if isinstance(st, ast.Assign) and len(st.targets) == 1 and _bb_key(st.targets[0]):
                key = _bb_key(st.targets[0])
                value = _constant(st.value, fn)
                if isinstance(st.value, ast.Constant) and st.value.value is None:
                    value = math.nan  # None: NaN
                if value is not None and key not in _PERCEPTION:
                    self.keys[key] = ("double", _literal(float(value)))
                    continue
            raise self.fail(fn, st, "on_setup() may only open a random stream (self.x = self.context.rng('Name', "
                                    "self.name)), give state fields (self._x) first values, and blackboard keys a "
                                    "first number")

    # -- functions ----------------------------------------------------------------------------------
    def function(self, fn: _Fn) -> str:
        node = fn.node
        args = node.args
        if args.vararg or args.kwarg or args.kwonlyargs or args.posonlyargs:
            raise self.fail(fn, node, "a function's arguments are plain positional ones")
        names = [a.arg for a in args.args]
        if fn.owner is not None:
            names = names[1:]  # self
            plain = args.args[1:]
        else:
            plain = args.args
        fn.numpy = fn.owner is None and any("ndarray" in _annotation(x) for x in [*(a.annotation for a in plain),
                                                                                node.returns])
        self.arg_types(fn, plain)
        says_none = node.returns is None or (isinstance(node.returns, ast.Constant) and node.returns.value is None)
        fn.returns = None if says_none else _ANNOT.get(_annotation(node.returns))
        if not says_none and _annotation(node.returns).startswith("tuple["):
            fn.returns, fn.results = _TUPLE, self.tuples.get(fn.c_name)
        if not says_none and fn.returns is None:
            raise self.fail(fn, node, "a function returns float, int, bool, Status or None")
        if node.name == "update" and fn.owner is not None:
            fn.returns = _STATUS
        if fn.returns == _REAL:  # a float result is a double where the function returns one (the clock's)
            fn.returns = _DOUBLE if fn.numpy else self.returns.get(fn.c_name, _REAL)
        for a, d in zip(plain[len(plain) - len(args.defaults):], args.defaults):
            fn.defaults[a.arg] = d
        fn.order = names
        self.signatures[fn.c_name] = fn
        fn.locals.update(self.local_types.get(fn.c_name, {}))
        self.active.append(fn.c_name)
        body = self.block(fn, [s for s in node.body if not _is_docstring(s)], 1)
        self.active.pop()
        if fn.returns in (_REAL, _DOUBLE) and fn.seen_returns:
            self.returns[fn.c_name] = _settle(_join(fn.seen_returns, _REAL))
        if fn.returns == _TUPLE and fn.results is not None:
            self.tuples[fn.c_name] = [_settle(t) for t in fn.results]
        self.local_types[fn.c_name] = dict(fn.locals)
        if fn.owner is not None:
            body.insert(0, "    (void)c; (void)p; (void)st;")
        decls = [f"    {_ct(t)} {_local(n)};" for n, t in fn.locals.items()]
        ret = _ct(fn.returns) if fn.returns and fn.returns != _TUPLE else "void"
        signature = self.signature(fn, ret)
        if fn.returns and fn.returns != _TUPLE and not _ends_in_return(node.body):
            raise self.fail(fn, node.body[-1], "a function that returns a value ends with a return")
        return "\n".join([f"/* {_comment(fn.shown)}:{fn.line0} {_comment(node.name)} */", signature, "{", *decls, *body, "}"])

    def arg_types(self, fn: _Fn, plain: list[ast.arg]) -> None:
        """Each argument's type, from its annotation (and, for a str or an array, what the callers pass)."""
        hints = self.hints.get(fn.c_name, {})
        for k, a in enumerate(plain):
            t = _ANNOT.get(_annotation(a.annotation))
            if t is None:
                raise self.fail(fn, a, f"argument '{a.arg}' needs an annotation: float, int, bool, str (a range beam's "
                                       "name, or a parameter's choice), dict[str, float | None] (the range beams) or "
                                       "np.ndarray (in a numpy function)")
            if k in hints and (t == _BEAM or "ndarray" in _annotation(a.annotation)):
                t = hints[k]  # a parameter's choice passed on (compared with its choices); an array of ints
            if fn.numpy and t == _REAL:
                t = _DOUBLE  # in a numpy function, numbers are numpy's: double
            fn.args[a.arg] = t

    def signature(self, fn: _Fn, ret: str) -> str:
        args = [f"{_ct(t)} {_local(n)}" for n, t in fn.args.items()]
        if fn.returns == _TUPLE:
            args += [f"{_ct(t)} *bt_r{k}" for k, t in enumerate(fn.results or [])]
        if fn.owner is not None:
            args = ["bt_seek_ctx *c", f"{self.name}_params *p", f"{self.name}_state *st", *args]
        return f"static {ret} {fn.c_name}({', '.join(args) or 'void'})"

    def block(self, fn: _Fn, body: list[ast.stmt], depth: int) -> list[str]:
        """The statements' C; consecutive array statements fused into one loop over their elements."""
        out: list[str] = []
        run: _Group | None = None
        pad = "    " * depth
        for st in body:
            g = _Group()
            outer, self.group = self.group, g
            try:
                lines = self.statement(fn, st, depth + 1)
            finally:
                self.group = outer
            if not g.vector:
                if run is not None:
                    out += self.fuse(fn, run, pad)
                    run = None
                out += [line[4:] if line.startswith("    ") else line for line in lines]
                continue
            if not isinstance(st, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
                raise self.fail(fn, st, "an array (a numpy expression) is assigned, to a local or to an array field "
                                        "(self._x), or reduced (k = int(np.argmin(a))); an if, a for, a return or a "
                                        "call reads one element (self._x[i])")
            if run is not None and run.results & {n.id for n in ast.walk(st) if isinstance(n, ast.Name)}:
                out += self.fuse(fn, run, pad)  # it reads a reduction's result: after that loop
                run = None
            if run is None:
                run = _Group()
            run.lens += g.lens
            run.pre += g.pre
            run.body += lines
            run.post += g.post
            run.names |= g.names
            run.results |= g.results
        if run is not None:
            out += self.fuse(fn, run, pad)
        return out

    def fuse(self, fn: _Fn, run: _Group, pad: str) -> list[str]:
        """One loop over the elements of a run of array statements: as many as the shortest array they touch."""
        lens = list(dict.fromkeys(run.lens))
        n = lens[0]
        for other in lens[1:]:
            n = f"bt_min_i({n}, {other})"
        fn.locals["bt_k"] = _INT
        fn.locals["bt_n"] = _INT
        fn.vec_live -= run.names
        fn.vec_dead |= run.names
        return [*(pad + line for line in run.pre), f"{pad}bt_n = {n};", f"{pad}for (bt_k = 0; bt_k < bt_n; bt_k++) {{",
                *run.body, f"{pad}}}", *(pad + line for line in run.post)]

    def need_group(self, fn: _Fn, e: ast.AST) -> _Group:
        if self.group is None or fn.numpy:
            raise self.fail(fn, e, "an array is made or read whole in a behaviour's method, in an assignment (in a "
                                   "numpy function, an array argument is one element)")
        self.group.vector = True
        return self.group

    def statement(self, fn: _Fn, st: ast.stmt, depth: int) -> list[str]:
        pad = "    " * depth
        if isinstance(st, ast.Return):
            if st.value is None:
                return [f"{pad}return;"]
            if fn.returns == _TUPLE:
                return self.return_tuple(fn, st, pad)
            code, t = self.expr(fn, st.value)
            if fn.returns is None:
                raise self.fail(fn, st, "a function that returns a value says so (-> float, int, bool or Status)")
            if fn.returns in (_REAL, _DOUBLE):
                fn.seen_returns = _join(fn.seen_returns, t)
            return [f"{pad}return {_as(code, t, fn.returns)};"]
        if isinstance(st, ast.If):
            test, _ = self.expr(fn, st.test)
            out = [f"{pad}if ({_strip(test)}) {{", *self.block(fn, st.body, depth + 1)]
            if st.orelse:
                out += [f"{pad}}} else {{", *self.block(fn, st.orelse, depth + 1)]
            return out + [f"{pad}}}"]
        if isinstance(st, ast.For):
            return self.loop(fn, st, depth)
        if isinstance(st, ast.Assign):
            if len(st.targets) != 1:
                raise self.fail(fn, st, "one target an assignment")
            return self.assign(fn, st.targets[0], st.value, depth, st)
        if isinstance(st, ast.AugAssign) and type(st.op) in _BINOP:
            value = ast.BinOp(left=_load(st.target), op=st.op, right=st.value)
            ast.copy_location(value, st)
            return self.assign(fn, st.target, value, depth, st)
        if isinstance(st, ast.AnnAssign) and st.value is not None:
            return self.assign(fn, st.target, st.value, depth, st)
        if isinstance(st, ast.Expr) and isinstance(st.value, ast.Call):
            code = self.call_statement(fn, st.value)
            return [f"{pad}{code};"] if code else []
        if isinstance(st, ast.Pass):
            return []
        raise self.fail(fn, st, f"a {type(st).__name__} statement is not in the subset (assignments, if, for over "
                                "range(N), return, calls)")

    def return_tuple(self, fn: _Fn, st: ast.Return, pad: str) -> list[str]:
        """``return a, b`` from a function annotated ``-> tuple[...]``: its results through pointers."""
        if not isinstance(st.value, ast.Tuple):
            raise self.fail(fn, st, "a function annotated -> tuple[...] returns a tuple (return a, b)")
        values = [self.expr(fn, v) for v in st.value.elts]
        if fn.results is None or len(fn.results) != len(values):
            if fn.results is not None and len(fn.results) != len(values):
                raise self.fail(fn, st, "every return gives as many results")
            fn.results = [t for _, t in values]
        else:
            fn.results = [_join(have, t) for have, (_, t) in zip(fn.results, values)]
        wants = self.tuples.get(fn.c_name, [_settle(t) for t in fn.results])
        return [*(f"{pad}*bt_r{k} = {_strip(_as(code, t, wants[k]))};" for k, (code, t) in enumerate(values)),
                f"{pad}return;"]

    def loop(self, fn: _Fn, st: ast.For, depth: int) -> list[str]:
        pad = "    " * depth
        it = st.iter
        beams = _beam_tuple(it, fn)
        if beams is not None and isinstance(st.target, ast.Name) and not st.orelse:
            k, var = f"bt_i{st.lineno}", st.target.id
            fn.locals[k] = _INT
            fn.locals[var] = _BEAM
            items = ", ".join(f"BT_BEAM_{b.upper()}" for b in beams)
            return [f"{pad}{{", f"{pad}    static const int32_t bt_each{st.lineno}[{len(beams)}] = {{{items}}};",
                    f"{pad}    for ({k} = 0; {k} < {len(beams)}; {k}++) {{",
                    f"{pad}        {_local(var)} = bt_each{st.lineno}[{k}];",
                    *self.block(fn, st.body, depth + 2), f"{pad}    }}", f"{pad}}}"]
        if not (isinstance(st.target, ast.Name) and isinstance(it, ast.Call) and _dotted(it.func) == "range"
                and len(it.args) == 1 and not st.orelse):
            raise self.fail(fn, st, "a for loop is `for i in range(N):`, N a constant, with no else")
        n = _constant(it.args[0], fn)
        if not isinstance(n, int) or isinstance(n, bool) or not 0 <= n <= MAX_LOOP:
            raise self.fail(fn, st, f"a for loop's range(N) has a constant N from 0 to {MAX_LOOP}, so its time is bounded")
        var = st.target.id
        fn.locals[var] = _INT
        return [f"{pad}for ({_local(var)} = 0; {_local(var)} < {n}; {_local(var)}++) {{",
                *self.block(fn, st.body, depth + 1), f"{pad}}}"]

    def assign(self, fn: _Fn, target: ast.expr, value: ast.expr, depth: int, st: ast.stmt) -> list[str]:
        pad = "    " * depth
        if (isinstance(target, ast.Name) and target.id == "_") or _self_attr(target) == "feedback_message":
            return []  # a result thrown away; display only (the C shows no feedback): the value is not translated
        reduction = _reduction(value)
        if reduction is not None and isinstance(target, ast.Name):
            return self.reduce(fn, target.id, *reduction, pad, st)
        if isinstance(target, ast.Tuple) and isinstance(value, ast.Call):
            return self.assign_results(fn, target, value, pad, st)
        if isinstance(target, ast.Tuple) and isinstance(value, ast.Subscript):
            return self.assign_row(fn, target, value, pad, st)
        if isinstance(target, ast.Tuple):
            return self.assign_tuple(fn, target, value, pad, st)
        wide, self.wide = self.wide, _self_attr(target) in self.doubles  # a doubles field's value: computed in double
        try:
            code, t = self.expr(fn, value)
        finally:
            self.wide = wide
        return self.store(fn, target, code, t, pad, st)

    def store(self, fn: _Fn, target: ast.expr, code: str, t: str, pad: str, st: ast.stmt) -> list[str]:
        """``target = <code, of type t>``: a local, a state field, a blackboard key (or a name for the beams)."""
        if isinstance(target, ast.Name) and target.id == "_":
            return []
        attr = _self_attr(target)
        if attr is not None and attr in self.arrays:
            if not _is_v(t):
                raise self.fail(fn, st, f"self.{attr} is an array (arrays = ...): it is given a whole array "
                                        f"(np.zeros(n), [0.0] * n, a numpy expression) or one element (self.{attr}[i])")
            g = self.need_group(fn, st)
            g.lens.append(str(self.arrays[attr]))
            g.post.append(f"st->s{attr}_n = bt_n;")
            self.state[attr] = self.field_type(attr, self.state.get(attr), t)
            return [f"{pad}st->s{attr}[bt_k] = {_strip(_as(code, t, self.state[attr]))};"]
        if attr is not None:
            if _is_v(t):
                raise self.fail(fn, st, f"self.{attr} is given an array: declare it, arrays = {{'{attr}': N}} on the "
                                        "class, N the most elements it holds")
            self.state[attr] = self.field_type(attr, self.state.get(attr), t)
            return [f"{pad}st->s{attr} = {_as(code, t, self.state[attr])};"]
        if isinstance(target, ast.Subscript) and _self_attr(target.value) in self.arrays:
            if _is_v(t):
                raise self.fail(fn, st, "one element (self._x[i]) is given one number")
            attr = _self_attr(target.value)
            index = self.index(fn, target, attr)
            self.state[attr] = self.field_type(attr, self.state.get(attr), t)
            return [f"{pad}st->s{attr}[{index}] = {_strip(_as(code, t, self.state[attr]))};"]
        key = _bb_key(target)
        if key is not None:
            return self.assign_key(fn, key, code, t, pad, st)
        if isinstance(target, ast.Name):
            if target.id in fn.args:
                raise self.fail(fn, st, f"an argument ('{target.id}') is not assigned; use a new local")
            if t in (_RANGES, _POSE_T):  # a name for the range beams or the pose: no C variable
                fn.aliases[target.id] = (code, t)
                return []
            if _is_v(t):  # an array local: one element in the fused loop
                g = self.need_group(fn, st)
                g.names.add(target.id)
                fn.vec_live.add(target.id)
                fn.vec_dead.discard(target.id)
            elif _is_v(fn.locals.get(target.id, "")):
                raise self.fail(fn, st, f"'{target.id}' holds an array: a number goes in a new local")
            fn.locals[target.id] = _settle(_join(fn.locals.get(target.id), t))
            return [f"{pad}{_local(target.id)} = {_strip(_as(code, t, fn.locals[target.id]))};"]
        raise self.fail(fn, st, "an assignment's target is a local name, self._field, self.bb.key or a tuple of them")

    def reduce(self, fn: _Fn, name: str, how: str, arg: ast.expr, pad: str, st: ast.stmt) -> list[str]:
        """``k = int(np.argmin(a))``, ``m = float(np.max(a))``: a reduction in the fused loop, as numpy's (the first
        of equals; a NaN, the first, wins), its result known after the loop."""
        code, t = self.expr(fn, arg)
        if not _is_v(t) or _el(t) not in _NUMBERS:
            raise self.fail(fn, st, f"{how}() reduces an array of numbers")
        g = self.need_group(fn, st)
        op, index = _REDUCE[how]
        et = _settle(_el(t))
        elem, best = f"bt_e{st.lineno}", f"bt_m{st.lineno}"
        fn.locals[elem] = et
        fn.locals[best] = et
        g.pre.append(f"{best} = 0;")
        if index:
            fn.locals[name] = _INT
            g.pre.append(f"{_local(name)} = 0;")
        else:
            fn.locals[name] = _settle(_join(fn.locals.get(name), et))
            g.post.append(f"{_local(name)} = {_as(best, et, fn.locals[name])};")
        g.results.add(name)
        take = f" {_local(name)} = bt_k;" if index else ""
        return [f"{pad}{elem} = {_strip(_as(code, t, et))};",
                f"{pad}if (bt_k == 0 || (!bt_isnan({best}) && ({elem} {op} {best} || bt_isnan({elem})))) {{ "
                f"{best} = {elem};{take} }}"]

    def index(self, fn: _Fn, e: ast.Subscript, attr: str) -> str:
        """The C index of ``self._x[i]``: i an int, held inside the array (C has no IndexError)."""
        code, t = self.expr(fn, e.slice)
        if _el(t) != _INT or _is_v(t):
            raise self.fail(fn, e, f"self.{attr}[i]: i is an int")
        cap = self.arrays[attr]
        value = _constant(e.slice, fn)
        if isinstance(value, int):
            if not 0 <= value < cap:
                raise self.fail(fn, e, f"self.{attr}[{value}]: an index from 0 to {cap - 1} (the size arrays gives it)")
            return str(value)
        return f"bt_at({_strip(code)}, {cap})"

    def assign_tuple(self, fn: _Fn, target: ast.Tuple, value: ast.expr, pad: str, st: ast.stmt) -> list[str]:
        """``a, b = x, y``: every value first (as Python evaluates them; a constant as it is), then each target."""
        if not isinstance(value, ast.Tuple) or len(value.elts) != len(target.elts):
            raise self.fail(fn, st, "a tuple is assigned from a tuple of as many values (a, b = x, y)")
        values, out = [], []
        for k, v in enumerate(value.elts):
            code, t = self.expr(fn, v)
            if not isinstance(v, ast.Constant):
                tmp = f"bt_t{k}_{st.lineno}"
                fn.locals[tmp] = _settle(t)
                out.append(f"{pad}{tmp} = {_strip(_as(code, t, fn.locals[tmp]))};")
                code, t = tmp, fn.locals[tmp]
            values.append((code, t))
        for tgt, (code, t) in zip(target.elts, values):
            out += self.store(fn, tgt, code, t, pad, st)
        return out

    def assign_key(self, fn: _Fn, key: str, code: str, t: str, pad: str, st: ast.stmt) -> list[str]:
        """``self.bb.key = value``: a decision key of the runner's, or a key of its own (a double)."""
        if key in _PERCEPTION:
            if key not in _WRITABLE:
                raise self.fail(fn, st, f"the perception key '{key}' is the runner's; a behaviour may write "
                                        f"{', '.join(sorted(_WRITABLE))} and keys of its own")
            lhs, kt = _PERCEPTION[key]
        else:
            self.keys.setdefault(key, ("double", ""))
            lhs, kt = f"c->keys->{key}", _DOUBLE
        return [f"{pad}{lhs} = {_as(code, t, kt)};"]

    def assign_results(self, fn: _Fn, target: ast.Tuple, call: ast.Call, pad: str, st: ast.stmt) -> list[str]:
        """``a, b = f(x)``: a function's tuple of results, through temporaries."""
        code, t = self.expr(fn, call, results=True)
        callee = self.signatures.get(code.partition("(")[0])
        types = self.tuples.get(callee.c_name) if callee is not None else None
        types = types or (callee.results if callee is not None else None)
        if _el(t) != _TUPLE or types is None or len(types) != len(target.elts):
            raise self.fail(fn, st, "a tuple is assigned from a tuple of as many values, or a function returning one")
        temps = [f"bt_t{k}_{st.lineno}" for k in range(len(types))]
        for tmp, tt in zip(temps, types):
            fn.locals[tmp] = (_V if _is_v(t) else "") + _settle(tt)
        args = ", ".join(f"&{tmp}" for tmp in temps)
        out = [f"{pad}{code[:-1]}{', ' if not code.endswith('()') else ''}{args});"]
        for tgt, tmp in zip(target.elts, temps):
            out += self.store(fn, tgt, tmp, fn.locals[tmp], pad, st)
        return out

    def assign_row(self, fn: _Fn, target: ast.Tuple, value: ast.Subscript, pad: str, st: ast.stmt) -> list[str]:
        """``a, b = TABLE[beam]``: a row of a module dict of number tuples, keyed by beam names."""
        table = _dotted(value.value)
        rows = fn.globals.get(table) if table is not None else None
        if not (isinstance(rows, dict) and rows and all(k in _BEAMS for k in rows)
                and all(isinstance(v, tuple) and len(v) == len(target.elts) for v in rows.values())):
            raise self.fail(fn, st, "a, b = TABLE[beam] reads a module dict of tuples of numbers keyed by beam names")
        key, kt = self.expr(fn, value.slice)
        if kt != _BEAM:
            raise self.fail(fn, st, f"{table}[...] is indexed by a range beam's name")
        name = self.table(fn, table, rows, len(target.elts))
        out = []
        for k, tgt in enumerate(target.elts):
            out += self.store(fn, tgt, f"{name}[{_strip(key)}][{k}]", _LIT, pad, st)
        return out

    def table(self, fn: _Fn, table: str, rows: dict[str, tuple[Any, ...]], width: int) -> str:
        module = fn.globals.get("__name__", "m").rpartition(".")[2].strip("_").upper()
        c_name = f"BT_K_{module}_{table.upper()}"
        body = ", ".join("{" + ", ".join(_literal(float(x)) for x in rows.get(b, (math.nan,) * width)) + "}"
                         for b in _BEAMS)
        self.shared.setdefault(c_name, f"#ifndef {c_name}_D\n#define {c_name}_D\n/* {_comment(fn.globals.get('__name__', ''))}"
                                       f".{table}, by beam (BT_BEAM_*; NaN: no entry) */\n"
                                       f"static const double {c_name}[{len(_BEAMS)}][{width}] = {{{body}}};\n#endif")
        return c_name

    def call_statement(self, fn: _Fn, call: ast.Call) -> str:
        name = _dotted(call.func)
        if name is not None and name.startswith("self.command."):
            verb = name[len("self.command."):]
            if verb not in _COMMANDS or call.keywords:
                raise self.fail(fn, call, f"self.command.{verb}: the commands are "
                                          f"{', '.join(sorted(_COMMANDS))}, with positional arguments")
            c_fn, n = _COMMANDS[verb]
            if len(call.args) != n:
                raise self.fail(fn, call, f"self.command.{verb} takes {n} argument(s)")
            args = [_strip(_as(*self.expr(fn, a), _REAL)) for a in call.args]
            return f"{c_fn}({', '.join(['c', *args])})"
        if name == "self.context.declare_source":
            return "bt_declare(c)"
        code, _ = self.expr(fn, call)
        return _strip(code)

    # -- expressions: (C, type) -----------------------------------------------------------------------
    def expr(self, fn: _Fn, e: ast.expr, results: bool = False) -> tuple[str, str]:
        if isinstance(e, ast.Constant):
            return self.constant(fn, e)
        if isinstance(e, ast.Subscript):
            attr = _self_attr(e.value)
            if attr in self.arrays:
                return f"st->s{attr}[{self.index(fn, e, attr)}]", self.array_elem(attr)
            if isinstance(e.value, ast.Name) and _is_v(fn.locals.get(e.value.id, "")):
                raise self.fail(fn, e, f"'{e.value.id}' is an array local: one element is read from an array field "
                                       "(self._x[i]); a local's best is found by k = int(np.argmin(a))")
            return self.reading(fn, e, e.value, e.slice)
        if isinstance(e, ast.Name):
            return self.name_expr(fn, e)
        if isinstance(e, ast.Attribute):
            return self.attribute(fn, e)
        if isinstance(e, ast.BinOp):
            return self.binop(fn, e)
        if isinstance(e, ast.UnaryOp):
            return self.unary(fn, e)
        if isinstance(e, ast.BoolOp):
            return self.boolop(fn, e)
        if isinstance(e, ast.Compare):
            return self.compare(fn, e)
        if isinstance(e, ast.List):
            raise self.fail(fn, e, "a list is made as [number] * n, for an array field (self._x = [0.0] * N)")
        if isinstance(e, ast.IfExp):
            test = self.truth(fn, e.test)
            a, ta = self.expr(fn, e.body)
            b, tb = self.expr(fn, e.orelse)
            t = _join(ta, tb)
            return f"({test} ? {_as(a, ta, t)} : {_as(b, tb, t)})", t
        if isinstance(e, ast.Call):
            code, t = self.call(fn, e)
            if _el(t) == _TUPLE and not results:
                raise self.fail(fn, e, "a function returning a tuple is called as a, b = f(...)")
            return code, t
        raise self.fail(fn, e, f"a {type(e).__name__} expression is not in the subset (numbers, names, arithmetic, "
                               "comparisons, and/or/not, x if c else y, calls of the functions listed)")

    def unary(self, fn: _Fn, e: ast.UnaryOp) -> tuple[str, str]:
        code, t = self.expr(fn, e.operand)
        if isinstance(e.op, ast.Not) and not _is_v(t):
            return f"(!{code})", _BOOL
        if isinstance(e.op, ast.USub) and _el(t) in _NUMBERS:
            return f"(-{code})", t
        if isinstance(e.op, ast.UAdd) and _el(t) in _NUMBERS:
            return code, t
        raise self.fail(fn, e, "a unary operator is not, - or + on a number")

    def boolop(self, fn: _Fn, e: ast.BoolOp) -> tuple[str, str]:
        if isinstance(e.op, ast.Or) and len(e.values) == 2:
            a, ta = self.expr(fn, e.values[0])
            if ta == _BEAM:  # beam or "front": the beam, else the other
                b, tb = self.expr(fn, e.values[1])
                if tb not in (_BEAM, _NONE) or not isinstance(e.values[0], (ast.Name, ast.Attribute)):
                    raise self.fail(fn, e, "x or y on a beam's name is of a name and another beam")
                return f"({a} >= 0 ? {a} : {_as(b, tb, _BEAM)})", _BEAM
        op = " && " if isinstance(e.op, ast.And) else " || "
        parts = [self.truth(fn, v) for v in e.values]
        return "(" + op.join(parts) + ")", _BOOL

    def reading(self, fn: _Fn, e: ast.AST, beams: ast.expr, key: ast.expr) -> tuple[str, str]:
        """``ranges[beam]`` or ``ranges.get(beam)``: the beam's reading (NaN: None)."""
        code, t = self.expr(fn, beams)
        if t != _RANGES:
            raise self.fail(fn, e, "[...] reads the range beams (self.bb.ranges[beam]) or a row of a table (a, b = T[beam])")
        k, kt = self.expr(fn, key)
        if kt != _BEAM:
            raise self.fail(fn, e, "the range beams are read by a beam's name (front, back, left, right, up)")
        return f"{code}[{_strip(k)}]", _REAL

    def truth(self, fn: _Fn, e: ast.expr) -> str:
        code, t = self.expr(fn, e)
        if t == _BEAM:
            return f"({code} >= 0)"
        if t == _DOUBLE and code.startswith("c->keys->"):  # a key's truth: not None (NaN), not 0 or False
            return f"(!bt_isnan({code}) && {code} != 0.0)"
        if t not in (_BOOL, _INT):
            raise self.fail(fn, e, "a condition is a comparison or a bool (a number's truth is spelled out: x != 0)")
        return code

    def constant(self, fn: _Fn, e: ast.Constant) -> tuple[str, str]:
        v = e.value
        if isinstance(v, bool):
            return ("1" if v else "0"), _BOOL
        if isinstance(v, int):
            if not -(2**31) <= v < 2**31:
                raise self.fail(fn, e, "an int constant fits 32 bits")
            return str(v), _INT
        if isinstance(v, float):
            return _literal(v), _LIT
        if v is None:
            return "None", _NONE
        if isinstance(v, str) and v in _BEAMS:
            return f"BT_BEAM_{v.upper()}", _BEAM
        raise self.fail(fn, e, f"the constant {v!r} has no C value here (numbers and bools; None only as a "
                               "blackboard value or in `is None`)")

    def name_expr(self, fn: _Fn, e: ast.Name) -> tuple[str, str]:
        if e.id in fn.aliases:
            return fn.aliases[e.id]
        if e.id in fn.args:
            return _local(e.id), fn.args[e.id]
        if e.id in fn.locals:
            if _is_v(fn.locals[e.id]) and e.id not in fn.vec_live:
                raise self.fail(fn, e, f"'{e.id}' holds an array, read only in the array statements right after it is "
                                       "made (one loop in C): make it again, or keep it in an array field")
            return _local(e.id), fn.locals[e.id]
        value = fn.globals.get(e.id)
        if isinstance(value, (bool, int, float)):
            return self.module_constant(fn, e, e.id, value)
        raise self.fail(fn, e, f"'{e.id}' is not a local, an argument or a module constant (a number)")

    def module_constant(self, fn: _Fn, e: ast.AST, name: str, value: Any) -> tuple[str, str]:
        module = fn.globals.get("__name__", "m").rpartition(".")[2].strip("_").upper()
        c_name = f"BT_K_{module}_{name.upper()}"
        if isinstance(value, bool):
            text, t = ("1" if value else "0"), _BOOL
        elif isinstance(value, int):
            if not -(2**31) <= value < 2**31:
                raise self.fail(fn, e, f"the constant {name} fits 32 bits")
            text, t = str(value), _INT
        else:
            text, t = _literal(float(value)), _LIT
        self.shared.setdefault(c_name, f"#ifndef {c_name}\n#define {c_name} {text}  /* {_comment(fn.globals.get('__name__', ''))}.{name} */\n#endif")
        return c_name, t

    def attribute(self, fn: _Fn, e: ast.Attribute) -> tuple[str, str]:
        dotted = _dotted(e)
        if dotted is None:
            raise self.fail(fn, e, "an attribute is read from a name (self.p.x, self.bb.key, math.pi, Status.SUCCESS)")
        head, _, last = dotted.rpartition(".")
        if head in fn.aliases and fn.aliases[head][1] == _POSE_T and last in _POSE:  # pose = self.bb.pose; pose.x
            return _POSE[last], _REAL
        if head == "Status" and last in _STATUS_C:
            return _STATUS_C[last], _STATUS
        if head in ("math", "np", "numpy") and last in _MATH_CONST:
            return _MATH_CONST[last], _LIT
        if head == "self.p":
            return self.param(fn, e, last)
        if head == "self.bb.pose" and last in _POSE:
            return _POSE[last], _REAL
        if head == "self.bb":
            if last in _PERCEPTION:
                return _PERCEPTION[last]
            if last == "ranges":
                return "c->in->ranges", _RANGES
            if last == "pose":
                return "pose", _POSE_T
            if last == "team":
                raise self.fail(fn, e, "self.bb.team is a mapping, outside the subset: read the team one drone at a "
                                       "time, self.heard(k, \"key\") and self.heard_age(k) in for k in range(TEAM_MAX)")
            self.keys.setdefault(last, ("double", ""))
            return f"c->keys->{last}", _DOUBLE
        if head == "self" and last in self.arrays:  # a whole array: its element in the fused loop
            self.need_group(fn, e).lens.append(f"st->s{last}_n")
            return f"st->s{last}[bt_k]", _V + self.array_elem(last)
        if head == "self" and last.startswith("_") and last != self.rng_attr:
            first = self.check_default(fn, e, last)
            if last not in self.state:
                self.state[last] = self.field_type(last, None, first or _REAL)
            return f"st->s{last}", self.state[last]
        raise self.fail(fn, e, f"'{dotted}' is not in the subset (self.p.<param>, self.bb.<key>, self.bb.pose.<x|y|z|yaw>, "
                               "self._<field>, math.<constant>, Status.<status>, a module constant)")

    def array_elem(self, attr: str) -> str:
        if attr not in self.state:
            self.state[attr] = _DOUBLE if attr in self.doubles else _REAL
        return self.state[attr]

    def check_default(self, fn: _Fn, e: ast.AST, attr: str) -> str | None:
        """A state field's first value on the class (``_casts = 0``): a number, set when the tree starts; its type is
        the field's (None: the class gives none)."""
        for k in self.mro:
            if attr in vars(k):
                value = vars(k)[attr]
                if not isinstance(value, (bool, int, float)) or (isinstance(value, int) and not -(2**31) <= value < 2**31):
                    raise self.fail(fn, e, f"self.{attr}: the class gives it the first value {value!r}; a state field's "
                                           "first value is a number (int in 32 bits, float or bool)")
                self.defaults[attr] = value
                return _BOOL if isinstance(value, bool) else _INT if isinstance(value, int) else _REAL
        return None

    def param(self, fn: _Fn, e: ast.AST, name: str) -> tuple[str, str]:
        p = self.params.get(name)
        if p is None:
            raise self.fail(fn, e, f"self.p.{name}: not one of its params ({', '.join(self.params) or 'none'})")
        if p.type is float:
            return f"p->{name}", _REAL
        if p.type is int:
            return f"p->{name}", _INT
        if p.type is bool:
            return f"p->{name}", _BOOL
        if p.type is str and p.choices:
            return f"p->{name}", f"choice:{name}"
        raise self.fail(fn, e, f"self.p.{name}: a text parameter reaches C only with a fixed set of choices")

    def binop(self, fn: _Fn, e: ast.BinOp) -> tuple[str, str]:
        if isinstance(e.left, ast.List) and isinstance(e.op, ast.Mult):  # [0.0] * n: an array of n
            return self.creator(fn, e, e.right, e.left.elts[0] if len(e.left.elts) == 1 else None)
        a, ta = self.expr(fn, e.left)
        b, tb = self.expr(fn, e.right)
        vec = _V if _is_v(ta) or _is_v(tb) else ""
        ea, eb = _el(ta), _el(tb)
        if isinstance(e.op, (ast.BitAnd, ast.BitOr)) and ea == eb == _BOOL:  # numpy's elementwise and, or
            return f"({a} {'&&' if isinstance(e.op, ast.BitAnd) else '||'} {b})", vec + _BOOL
        if ea not in _NUMBERS or eb not in _NUMBERS:
            raise self.fail(fn, e, "arithmetic is on numbers (float or int)")
        t = _join(ea, eb)
        if (vec or fn.numpy or self.wide) and t == _REAL:
            t = _DOUBLE  # numpy's arithmetic, and a doubles field's: in double
        if isinstance(e.op, ast.Pow):
            if isinstance(e.right, ast.Constant) and e.right.value == 2:
                return f"({_as(a, ea, t)} * {_as(a, ea, t)})", vec + t  # x ** 2: x * x, as numpy and pow round it
            return f"(pow)({_strip(_as(a, ea, _DOUBLE))}, {_strip(_as(b, eb, _DOUBLE))})", vec + _DOUBLE
        if isinstance(e.op, (ast.Mod, ast.FloorDiv)) and t == _INT:
            helper = "bt_imod" if isinstance(e.op, ast.Mod) else "bt_ifloordiv"  # Python's: floor, the divisor's sign
            return f"{helper}({_strip(a)}, {_strip(b)})", vec + _INT
        if isinstance(e.op, ast.Mod):
            t = _DOUBLE if t == _LIT else t
            helper = "bt_pymod" if t == _DOUBLE else "bt_pymod_r"
            return f"{helper}({_strip(_as(a, ea, t))}, {_strip(_as(b, eb, t))})", vec + t
        if type(e.op) not in _BINOP:
            raise self.fail(fn, e, "the arithmetic operators are + - * / ** and %, and // on ints")
        if isinstance(e.op, ast.Div) and t == _INT:
            t = _DOUBLE if vec or fn.numpy or self.wide else _REAL  # Python's / is a float's
        return f"({_as(a, ea, t)} {_BINOP[type(e.op)]} {_as(b, eb, t)})", vec + t

    def creator(self, fn: _Fn, e: ast.AST, length: ast.expr, value: ast.expr | None) -> tuple[str, str]:
        """An array of ``length`` elements, each ``value`` (a number): np.zeros, np.ones, np.full, [x] * n."""
        if value is None:
            raise self.fail(fn, e, "an array is made of one number, n times: np.zeros(n), np.full(n, x), [0.0] * n")
        n, nt = self.expr(fn, length)
        if nt != _INT:
            raise self.fail(fn, e, "an array's length is an int")
        code, t = self.expr(fn, value)
        if _is_v(t) or t not in _NUMBERS:
            raise self.fail(fn, e, "an array is made of one number, n times")
        self.need_group(fn, e).lens.append(_strip(n))
        return code, _V + t

    def compare(self, fn: _Fn, e: ast.Compare) -> tuple[str, str]:
        parts = []
        left = e.left
        vec = False
        for op, right in zip(e.ops, e.comparators):
            if isinstance(op, (ast.Is, ast.IsNot)):
                if not (isinstance(right, ast.Constant) and right.value is None):
                    raise self.fail(fn, e, "`is` compares with None only")
                code, t = self.expr(fn, left)
                if t == _BEAM:
                    parts.append(f"{code} < 0" if isinstance(op, ast.Is) else f"{code} >= 0")
                    left = right
                    continue
                if t not in (_DOUBLE, _REAL):
                    raise self.fail(fn, e, "`is None` asks of a number that may be None (a signal key, a field set to None)")
                test = f"bt_isnan({_strip(code)})"
                parts.append(test if isinstance(op, ast.Is) else f"!{test}")
            elif type(op) in _CMPOP:
                code, v = self.plain_compare(fn, e, left, op, right)
                parts.append(code)
                vec = vec or v
            else:
                raise self.fail(fn, e, "the comparisons are < <= > >= == != and is (not) None")
            left = right
        return ("(" + " && ".join(parts) + ")" if len(parts) > 1 else parts[0]), (_V if vec else "") + _BOOL

    def plain_compare(self, fn: _Fn, e: ast.AST, left: ast.expr, op: ast.cmpop, right: ast.expr) -> tuple[str, bool]:
        a, ta = self.expr(fn, left)
        if ta.startswith("choice:") or (isinstance(left, ast.Constant) and isinstance(left.value, str)):
            return self.choice_compare(fn, e, left, op, right), False
        b, tb = self.expr(fn, right)
        vec = _is_v(ta) or _is_v(tb)
        ta, tb = _el(ta), _el(tb)
        if (ta == _BEAM and tb == _NONE) or (ta == _NONE and tb == _BEAM):
            raise self.fail(fn, e, "a beam is compared with None by `is None`")
        if (ta in _NUMBERS and tb in _NUMBERS) or ta == tb:
            t = _join(ta, tb)
            if (vec or fn.numpy) and t == _REAL:
                t = _DOUBLE
            return f"{_as(a, ta, t)} {_CMPOP[type(op)]} {_as(b, tb, t)}", vec
        raise self.fail(fn, e, f"a comparison of a {ta} with a {tb}")

    def choice_compare(self, fn: _Fn, e: ast.AST, left: ast.expr, op: ast.cmpop, right: ast.expr) -> str:
        if isinstance(left, ast.Constant):
            left, right = right, left
        a, ta = self.expr(fn, left)
        p = self.params[ta.partition(":")[2]]
        if not (isinstance(right, ast.Constant) and isinstance(right.value, str)) or type(op) not in (ast.Eq, ast.NotEq):
            raise self.fail(fn, e, f"self.p.{p.name} is compared (== or !=) with one of its choices, a string")
        if right.value not in p.choices:
            raise self.fail(fn, e, f"{right.value!r} is not one of self.p.{p.name}'s choices "
                                   f"({', '.join(map(str, p.choices))})")
        return f"{a} {_CMPOP[type(op)]} {list(p.choices).index(right.value)}"

    def call(self, fn: _Fn, e: ast.Call) -> tuple[str, str]:
        if e.keywords:
            raise self.fail(fn, e, "calls take positional arguments only")
        name = _dotted(e.func)
        if name is None and isinstance(e.func, ast.Attribute) and isinstance(e.func.value, ast.Call) \
                and _dotted(e.func.value.func) == "super" and not e.func.value.args and fn.owner is not None:
            return self.method_call(fn, e, e.func.attr, after=fn.owner)
        if isinstance(e.func, ast.Attribute) and e.func.attr == "get" and len(e.args) == 1:
            return self.reading(fn, e, e.func.value, e.args[0])
        if name == "float" and len(e.args) == 1 and isinstance(e.args[0], ast.Constant) \
                and e.args[0].value in ("inf", "-inf", "nan"):
            return {"inf": "((double)INFINITY)", "-inf": "(-(double)INFINITY)", "nan": "((double)NAN)"}[e.args[0].value], _LIT
        if name is None:
            raise self.fail(fn, e, "a call is of a name (a function, self.method, math.f, abs, min, max)")
        found = self.context_call(fn, e, name)
        if found is not None:
            return found
        if name.startswith(("np.", "numpy.")):
            return self.np_call(fn, e, name.partition(".")[2])
        if name.startswith("self.") and name.count(".") == 1:
            return self.method_call(fn, e, name[5:], after=None)
        args = [self.expr(fn, a) for a in e.args]
        found = self.builtin_call(fn, e, name, args)
        if found is not None:
            return found
        if self.rng_attr and name in (f"self.{self.rng_attr}.random", f"self.{self.rng_attr}.uniform"):
            if name.endswith("random") and not args:
                return "bt_rng_random(&st->rng)", _DOUBLE
            if name.endswith("uniform") and len(args) == 2:  # random.uniform: a + (b - a) * random()
                a, b = (_as(c, t, _DOUBLE) for c, t in args)
                return f"({a} + ({b} - {a}) * bt_rng_random(&st->rng))", _DOUBLE
            raise self.fail(fn, e, "the random stream gives random() and uniform(a, b)")
        target = fn.globals.get(name) if "." not in name else None
        if inspect.isfunction(target):
            return self.function_call(fn, e, target, name)
        raise self.fail(fn, e, f"{name}() is not in the subset (its own methods, module functions, math's functions, "
                               "abs, min and max of two, float, the random stream's random() and uniform())")

    def context_call(self, fn: _Fn, e: ast.Call, name: str) -> tuple[str, str] | None:
        """What the run gives a behaviour by call: the clock (``self.now()``), the team (``self.heard``,
        ``self.heard_age``) and an array's length; None for another call."""
        if name == "self.now" and not e.args:
            return "((double)c->in->t_ns * 1e-9)", _DOUBLE
        if name in ("self.heard", "self.heard_age"):
            return self.team_read(fn, e, name[5:])
        if name == "len" and len(e.args) == 1 and _self_attr(e.args[0]) in self.arrays:
            return f"st->s{_self_attr(e.args[0])}_n", _INT
        return None

    def team_read(self, fn: _Fn, e: ast.Call, name: str) -> tuple[str, str]:
        """``self.heard(k, "key")`` and ``self.heard_age(k)``: the team's arrays (``bt_team_value``, ``bt_team_age``),
        a key by its index in the tree's shares (``BT_SHARE_<key>``, which the tree's header defines)."""
        want = 2 if name == "heard" else 1
        if not self.reads_team:
            raise self.fail(fn, e, f"self.{name} reads the team: the class declares it (reads = (..., \"team\"))")
        if len(e.args) != want:
            raise self.fail(fn, e, "self.heard(drone, \"key\") and self.heard_age(drone) take a drone number"
                                   + (" and a key" if want == 2 else ""))
        code, t = self.expr(fn, e.args[0])
        if _el(t) not in (_INT, _LIT) or _is_v(t):
            raise self.fail(fn, e, f"self.{name}'s drone is an int (a loop's index over range(TEAM_MAX))")
        k = _strip(_as(code, t, _INT))
        if name == "heard_age":
            return f"bt_team_age(c, {k})", _DOUBLE
        key = e.args[1]
        if not (isinstance(key, ast.Constant) and isinstance(key.value, str) and key.value.isidentifier()
                and key.value.isascii()):
            raise self.fail(fn, e, "self.heard's key is a constant string, a blackboard key's name")
        self.team_keys.setdefault(key.value, None)
        return f"bt_team_value(c, {k}, BT_SHARE_{key.value})", _REAL

    def np_call(self, fn: _Fn, e: ast.Call, name: str) -> tuple[str, str]:
        """numpy, elementwise: an array's elements one by one in the fused loop (a number's: as it is)."""
        if name in ("zeros", "ones") and len(e.args) == 1:
            return self.creator(fn, e, e.args[0], ast.copy_location(ast.Constant(0.0 if name == "zeros" else 1.0), e))
        if name == "full" and len(e.args) == 2:
            return self.creator(fn, e, e.args[0], e.args[1])
        if name == "arange" and len(e.args) == 1:
            n, nt = self.expr(fn, e.args[0])
            if nt != _INT:
                raise self.fail(fn, e, "np.arange(n): n is an int")
            self.need_group(fn, e).lens.append(_strip(n))
            return "bt_k", _V + _INT
        if "np." + name in _REDUCE:
            raise self.fail(fn, e, f"np.{name}() is assigned to a local of its own (k = int(np.{name}(a)))")
        args = [self.expr(fn, a) for a in e.args]
        vec = _V if any(_is_v(t) for _, t in args) else ""
        if any(_el(t) not in (*_NUMBERS, _BOOL) for _, t in args):
            raise self.fail(fn, e, f"np.{name}() is of numbers")
        if _NP_FN.get(name) == len(args):
            conv = ", ".join(_strip(_as(c, t, _DOUBLE)) for c, t in args)
            return f"({_NP_C.get(name, name)})({conv})", vec + _DOUBLE
        if name in ("maximum", "minimum") and len(args) == 2:
            conv = ", ".join(_strip(_as(c, t, _DOUBLE)) for c, t in args)
            return f"bt_np_{name[:3]}({conv})", vec + _DOUBLE
        if name == "where" and len(args) == 3:
            (c, tc), (a, ta), (b, tb) = args
            if _el(tc) != _BOOL:
                raise self.fail(fn, e, "np.where(condition, a, b): the condition is a comparison or a bool")
            t = _join(_el(ta), _el(tb))
            t = _DOUBLE if t in (_REAL, _LIT) else t
            return f"({c} ? {_as(a, ta, t)} : {_as(b, tb, t)})", vec + t
        raise self.fail(fn, e, f"np.{name}() is not in the subset (np.zeros, ones, full, arange; sqrt, exp, log, log10, "
                               "sin, cos, tan, arctan, arctan2, hypot, tanh, floor, ceil, abs, maximum, minimum, where; "
                               "argmin, argmax, min, max assigned to a local)")

    def builtin_call(self, fn: _Fn, e: ast.Call, name: str, args: list[tuple[str, str]]) -> tuple[str, str] | None:
        """abs, min and max of two, float, int, bool, and math's functions; None for any other name."""
        if name == "bool" and len(args) == 1 and not _is_v(args[0][1]):
            code, t = args[0]
            if t == _BOOL:
                return code, _BOOL
            if t == _DOUBLE and code.startswith("c->keys->"):
                return self.truth(fn, e.args[0]), _BOOL
            if t in _NUMBERS:
                return f"({code} != 0)", _BOOL
        if name == "int" and len(args) == 1 and not _is_v(args[0][1]) and args[0][1] in (*_NUMBERS, _BOOL):
            code, t = args[0]
            return (code, _INT) if t in (_INT, _BOOL) else (f"((int32_t){code})", _INT)  # toward zero, as Python's
        if any(t not in _NUMBERS for _, t in args) and name in _MATHS | {"abs", "min", "max", "float"}:
            raise self.fail(fn, e, f"{name}() is of numbers")
        if name in ("abs", "math.fabs") and len(args) == 1:
            code, t = args[0]
            if t == _INT and name == "abs":
                return f"bt_iabs({_strip(code)})", _INT
            if t == _REAL or t == _INT:
                return f"bt_fabs_r({_strip(_as(code, t, _REAL))})", _REAL
            return f"(fabs)({_strip(code)})", _DOUBLE if t == _DOUBLE else _LIT
        if name in ("min", "max") and len(args) == 2:
            (a, ta), (b, tb) = args
            t = _join(ta, tb)
            t = _DOUBLE if t == _LIT else t
            suffix = {_DOUBLE: "d", _REAL: "r", _INT: "i"}[t]
            return f"bt_{name}_{suffix}({_strip(_as(a, ta, t))}, {_strip(_as(b, tb, t))})", t
        if name == "float" and len(args) == 1:
            code, t = args[0]
            return (_as(code, t, _REAL), _REAL) if t == _INT else (code, t)
        if name in ("math.radians", "math.degrees") and len(args) == 1:
            code, t = args[0]
            t = _REAL if t == _INT else t
            factor = "(BT_PI / 180.0)" if name == "math.radians" else "(180.0 / BT_PI)"
            return f"({_as(code, args[0][1], t)} * {_as(factor, _LIT, t)})", t
        if name.startswith("math.") and _MATH_FN.get(name[5:]) == len(args):
            conv = ", ".join(_strip(_as(c, t, _DOUBLE)) for c, t in args)
            if any(t == _DOUBLE for _, t in args):
                return f"({name[5:]})({conv})", _DOUBLE
            return f"((bt_real)({name[5:]})({conv}))", _REAL  # the double function, as Python's; a float's result
        return None

    def method_call(self, fn: _Fn, e: ast.Call, name: str, after: type | None) -> tuple[str, str]:
        found = self.method(name, after)
        if found is None or not inspect.isfunction(inspect.unwrap(found[0])):
            raise self.fail(fn, e, f"self.{name}() is not a method of {self.name} below SeekBehaviour (its own "
                                   "methods only; now(), command and context as documented)")
        c_name = self.method_call_name(found[1], name)
        return self.emit_call(fn, e, found[0], found[1], c_name, ["c", "p", "st"])

    def function_call(self, fn: _Fn, e: ast.Call, target: Callable[..., Any], name: str) -> tuple[str, str]:
        module = target.__module__.rpartition(".")[2].strip("_")
        c_name = f"bt_d_{module}_{target.__name__}"
        return self.emit_call(fn, e, target, None, c_name, [])

    def emit_call(self, fn: _Fn, e: ast.Call, target: Callable[..., Any], owner: type | None, c_name: str,
                  lead: list[str]) -> tuple[str, str]:
        if c_name in self.active:
            raise self.fail(fn, e, f"{c_name[5:]} calls itself: the C has no recursion (its stack is bounded)")
        given = [self.expr(fn, a) for a in e.args]
        hints = {k: _el(t) for k, (_, t) in enumerate(given) if t.startswith("choice:") or t == _V + _INT}
        if hints:
            if self.hints.setdefault(c_name, hints) != hints:
                raise self.fail(fn, e, f"{c_name[5:]} is passed the choices of two parameters, or ints and floats in "
                                       "one array argument; one function, one type for each argument")
        callee = self.signatures.get(c_name) or self.translate(target, owner, c_name)
        order = callee.order
        if len(e.args) > len(order):
            raise self.fail(fn, e, f"{c_name}: too many arguments")
        vec = any(_is_v(t) for _, t in given)
        if vec and not callee.numpy:
            raise self.fail(fn, e, f"an array is passed to {c_name[5:]}, which is not a numpy function (one with "
                                   "np.ndarray in its annotations, applied to each element)")
        args = []
        for k, arg_name in enumerate(order):
            if k < len(e.args):
                code, t = given[k]
            elif arg_name in callee.defaults:
                code, t = self.expr(callee, callee.defaults[arg_name])
            else:
                raise self.fail(fn, e, f"argument '{arg_name}' is missing")
            args.append(_strip(_as(code, t, callee.args[arg_name])))
        ret = callee.returns or "void"
        return f"{c_name}({', '.join([*lead, *args])})", (_V if vec else "") + ret


def _assemble(functions: dict[str, tuple[str, bool]]) -> list[str]:
    """The prototypes, then the definitions; a module function (which several forms may share) guarded so that it is
    written once into a tree's C however many forms call it."""
    protos, defs = [], []
    for c_name, (text, module) in functions.items():
        sig = next(line for line in text.splitlines() if line.startswith("static ")) + ";"
        if module:
            guard = c_name.upper()
            protos.append(f"#ifndef {guard}_P\n#define {guard}_P\n{sig}\n#endif")
            defs.append(f"#ifndef {guard}_D\n#define {guard}_D\n{text}\n#endif")
        else:
            protos.append(sig)
            defs.append(text)
    return ["\n".join(protos), *defs] if protos else []


def _reduction(value: ast.expr) -> tuple[str, ast.expr] | None:
    """``np.argmin(a)`` (or int(...), float(...) of it): the reduction and its array; None for anything else."""
    while isinstance(value, ast.Call) and _dotted(value.func) in ("int", "float") and len(value.args) == 1:
        value = value.args[0]
    if isinstance(value, ast.Call) and len(value.args) == 1 and not value.keywords:
        name = (_dotted(value.func) or "").replace("numpy.", "np.")
        if name in _REDUCE:
            return name, value.args[0]
    return None


def _is_docstring(st: ast.stmt) -> bool:
    return isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant) and isinstance(st.value.value, str)


def _dotted(e: ast.AST | None) -> str | None:
    parts = []
    while isinstance(e, ast.Attribute):
        parts.append(e.attr)
        e = e.value
    if isinstance(e, ast.Name):
        parts.append(e.id)
        return ".".join(reversed(parts))
    return None


def _self_attr(e: ast.AST) -> str | None:
    d = _dotted(e)
    return d[5:] if d and d.startswith("self.") and d.count(".") == 1 else None


def _bb_key(e: ast.AST) -> str | None:
    d = _dotted(e)
    return d[8:] if d and d.startswith("self.bb.") and d.count(".") == 2 else None


def _load(target: ast.expr) -> ast.expr:
    node = ast.parse(ast.unparse(target), mode="eval").body
    return ast.copy_location(node, target)


def _constant(e: ast.expr, fn: _Fn) -> Any:
    if isinstance(e, ast.UnaryOp) and isinstance(e.op, (ast.USub, ast.UAdd)):  # -1.0e9, -LIMIT
        inner = _constant(e.operand, fn)
        return None if inner is None or isinstance(inner, bool) else (-inner if isinstance(e.op, ast.USub) else inner)
    if isinstance(e, ast.Constant) and isinstance(e.value, (int, float)):
        return e.value
    if isinstance(e, ast.Name) and isinstance(fn.globals.get(e.id), (int, float)):
        return fn.globals[e.id]
    return None


def _literal(v: float) -> str:
    if math.isnan(v):
        return "((double)NAN)"
    if math.isinf(v):
        return "((double)INFINITY)" if v > 0 else "(-(double)INFINITY)"
    text = repr(float(v))
    return text if v >= 0 else f"({text})"


def _join(a: str | None, b: str) -> str:
    """The type of an operation on an ``a`` and a ``b`` (or of a name given both): the wider number."""
    if _is_v(a) or _is_v(b):
        return _V + _join(_el(a) if a is not None else None, _el(b))
    if a is None or a == b or a == _NONE:
        return b
    if b == _NONE:
        return a
    pair = {a, b}
    if _LIT in pair:
        other = (pair - {_LIT}).pop()
        return _REAL if other in (_INT, _BOOL) else other
    if pair <= {_DOUBLE, _REAL, _INT}:
        return _DOUBLE if _DOUBLE in pair else _REAL
    if pair <= {_BOOL, _INT}:
        return _INT
    return b


def _settle(t: str) -> str:
    """A name's type: a constant it holds makes it a float (a ``bt_real``), and so does only ever None."""
    if _is_v(t):
        return _V + _settle(_el(t))
    return _REAL if t in (_LIT, _NONE) else t


def _annotation(e: ast.expr | None) -> str:
    return "" if e is None else (e.value if isinstance(e, ast.Constant) and isinstance(e.value, str) else ast.unparse(e))


def _beam_tuple(e: ast.expr, fn: _Fn) -> tuple[str, ...] | None:
    """The beams a ``for`` walks: a tuple of beam names, written out or a module constant (HORIZONTAL_BEAMS)."""
    if isinstance(e, ast.Tuple) and all(isinstance(x, ast.Constant) for x in e.elts):
        items = tuple(x.value for x in e.elts)  # type: ignore[attr-defined]
    elif isinstance(e, ast.Name):
        items = fn.globals.get(e.id)
    else:
        return None
    if isinstance(items, tuple) and items and all(isinstance(b, str) and b in _BEAMS for b in items):
        return items
    return None


def _is_v(t: str | None) -> bool:
    return bool(t) and t.startswith(_V)  # type: ignore[union-attr]


def _el(t: str) -> str:
    """An array's element type (a number's: itself)."""
    return t[len(_V):] if t.startswith(_V) else t


def _ct(t: str) -> str:
    t = _el(t)
    return "int32_t" if t.startswith("choice:") else _CTYPE[t]


def _as(code: str, have: str, want: str) -> str:
    """``code`` (of type ``have``) as a ``want``, every conversion written out (-Wconversion and -Wdouble-promotion
    hold the generated C to explicit ones); a constant meets a double as it is."""
    have, want = _el(have), _el(want)
    if have == want or want == _LIT or (have == _LIT and want == _DOUBLE):
        return code
    if have == _NONE:
        return "-1" if want == _BEAM else f"(({_CTYPE[want]})NAN)" if want in (_REAL, _DOUBLE) else "0"
    if re.fullmatch(r"-?\d+", code) and want in (_INT, _BOOL, _STATUS):
        return code
    return f"(({_CTYPE[want]}){code})"


def _strip(code: str) -> str:
    if code.startswith("(") and code.endswith(")"):
        depth = 0
        for k, ch in enumerate(code):
            depth += ch == "("
            depth -= ch == ")"
            if depth == 0 and k < len(code) - 1:
                return code
        return code[1:-1]
    return code


def _local(name: str) -> str:
    return name if name.startswith("bt_") else f"v_{name}"


def _comment(text: str) -> str:
    return "".join(ch if ch.isascii() and (ch.isalnum() or ch in "._ /") else "_" for ch in str(text))[:80]


def _ends_in_return(body: list[ast.stmt]) -> bool:
    last = body[-1]
    if isinstance(last, ast.Return):
        return True
    if isinstance(last, ast.If):
        return bool(last.orelse) and _ends_in_return(last.body) and _ends_in_return(last.orelse)
    return False


_CACHE: dict[type, CForm] = {}
_WARNED: set[type] = set()


def _warn_if_derivable(cls: type) -> None:
    """A behaviour that names a hand-written C form its Python could give: the form still wins, with a deprecation
    warning once per class (the compatibility promise: docs/plugins.md)."""
    if cls in _WARNED or not cls.runs_per_episode:
        return
    _WARNED.add(cls)
    try:
        derived_form(cls)
    except NotCompilable:
        return  # outside the subset: the hand-written form is the only C it has
    from ...errors import warn_deprecated_at

    warn_deprecated_at(cls, f"{cls.__name__} names a hand-written C form (c_form = {cls.c_form!r}), but its C can now "
                            "be derived from its Python: the hand-written form is still used, and deprecated; drop "
                            "c_form to use the derived one (docs/onboard.md, \"A behaviour's C\")")


def c_form_of(behaviour: Any, node_name: str) -> Any:
    """A behaviour node's C form: the one it names (``c_form``, or its ``c()``), else the one derived from its Python.

    Raises:
        NotCompilable: neither: the message names the node, and the file, line and rule of the first construct
            outside the subset.
    """
    form = behaviour.c()
    if form is not None:
        _warn_if_derivable(type(behaviour))
        return form
    if not type(behaviour).runs_per_episode:
        raise NotCompilable(f"node '{node_name}' ({type(behaviour).__name__}) has no C form: it reads the world "
                            "(runs_per_episode = False), which a drone never has")
    try:
        return derived_form(type(behaviour))
    except NotCompilable as exc:
        raise NotCompilable(f"node '{node_name}' ({type(behaviour).__name__}) has no C form: {exc}") from None


def derived_form(cls: type) -> CForm:
    """:func:`derive_cform`, once per class (a tree with many nodes of one behaviour derives it once)."""
    form = _CACHE.get(cls)
    if form is None:
        form = _CACHE[cls] = derive_cform(cls)
    return form


def derive_cform(cls: type) -> CForm:
    """The C form of behaviour class ``cls``, derived from its Python (see the module's docstring).

    Raises:
        NotCompilable: a construct outside the subset, as ``FILE:LINE: Class: rule``.
    """
    return _Deriver(cls).derive()

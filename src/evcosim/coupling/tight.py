"""Tight coupling: several subsystems, one state vector, one compiled right-hand side.

Given subsystems S_1..S_k and a connection list (output -> input), the assembled
system has y = [x_1; ...; x_k] and p = [p_1; ...; p_k]. One evaluation:

1. outputs v_j = g_j(t, x_j, u_j) in an order where every feedthrough input is
   computed before it is used (topological order of the feedthrough graph; a cycle
   is an algebraic loop and is refused); a subsystem whose inputs are all known by
   then and that offers a combined outputs-and-derivatives function is evaluated
   once;
2. inputs u_j gathered from the outputs they are connected to;
3. derivatives dx_j = f_j(t, x_j, u_j).

The assembly is emitted as Python source (a module with ``rhs``, ``outputs`` and
``events``, each ``@njit(cache=True)``, and ``projection`` when a member offers a
block projection onto its constraints) importing the subsystems' compiled
functions, so the whole right-hand side is a single compiled function with no
Python between the sub-models; the module is written once per topology into the
cache folder and loaded from there afterwards (numba caches its machine code).
Parameter values are data (``p``), and so are the bounds of each subsystem's
parameter block, so changing the values or the length of a table (a new cycle)
never recompiles.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from .._cache import generated_dir
from ..errors import ModelError
from ..solvers.base import OdeProblem
from ..subsystem import Subsystem


@dataclass(frozen=True)
class Connection:
    """``source`` ("sub.output") drives ``target`` ("sub.input")."""

    source: str
    target: str


def _split(sig: str) -> tuple[str, str]:
    if "." not in sig:
        raise ModelError(f"signal {sig!r} must be written 'subsystem.signal'")
    a, b = sig.split(".", 1)
    return a, b


class Assembly:
    """Subsystems wired together; builds the compiled tight-coupling problem.

    Attributes after construction: ``state_names`` ("sub.state"), ``output_names``
    ("sub.output"), slices ``x_slices[name]``, ``p_slices[name]``, ``v_slices[name]``
    into y, p and the stacked output vector.
    """

    def __init__(self, subsystems: list[Subsystem], connections: list[Connection | tuple[str, str]], *,
                 name: str = "", inputs: tuple[str, ...] = ()):
        names = [s.name for s in subsystems]
        if len(set(names)) != len(names):
            raise ModelError(f"subsystem names must be unique, got {names}")
        if name and name in names:
            raise ModelError(f"assembly {name!r}: a member has the assembly's own name")
        self.name = name
        self.inputs = tuple(inputs)   # the assembly's own inputs ("name.input" as a source)
        self.subsystems = list(subsystems)
        self.by_name = {s.name: s for s in subsystems}
        self._index = {s.name: k for k, s in enumerate(subsystems)}   # member -> position
        self.connections = [c if isinstance(c, Connection) else Connection(*c) for c in connections]
        self._wire()
        self._layout()
        self._calls = self._schedule()
        self._module: ModuleType | None = None

    # --- wiring --------------------------------------------------------------
    def _wire(self):
        self.source_of: dict[tuple[str, str], tuple[str, int]] = {}
        for c in self.connections:
            sa, so = _split(c.source)
            ta, ti = _split(c.target)
            if sa == self.name and self.inputs:
                if so not in self.inputs:
                    raise ModelError(f"connection {c.source} -> {c.target}: {sa!r} has no input {so!r}; "
                                     f"inputs are {self.inputs}")
                pos = self.inputs.index(so)
            elif sa not in self.by_name:
                raise ModelError(f"connection {c.source} -> {c.target}: no subsystem {sa!r}")
            else:
                pos = None
            if ta not in self.by_name:
                raise ModelError(f"connection {c.source} -> {c.target}: no subsystem {ta!r}")
            tgt = self.by_name[ta]
            if pos is None:
                src = self.by_name[sa]
                if so not in src.outputs:
                    raise ModelError(f"connection {c.source} -> {c.target}: {sa!r} has no output {so!r}; "
                                     f"outputs are {src.outputs}")
                pos = src.outputs.index(so)
            if ti not in tgt.inputs:
                raise ModelError(f"connection {c.source} -> {c.target}: {ta!r} has no input {ti!r}; "
                                 f"inputs are {tgt.inputs}")
            if (ta, ti) in self.source_of:
                raise ModelError(f"input {c.target} is connected twice")
            self.source_of[(ta, ti)] = (sa, pos)
        for s in self.subsystems:
            for i in s.inputs:
                if (s.name, i) not in self.source_of:
                    raise ModelError(f"input {s.name}.{i} is not connected")

    def _layout(self):
        # p = [signal scratch | block bounds (k + 1) | p_1 | ... | p_k]. The generated
        # functions read each block's bounds from p at run time: a parameter block's
        # length (a cycle's or a schedule's table) is data, and a new length must
        # not change the generated source, which would compile it again.
        self.x_slices, self.p_slices, self.v_slices = {}, {}, {}
        # scratch for the exchanged signals: the generated functions allocate nothing
        # per evaluation (an allocation costs more than a component)
        self.u_scratch, self.v_scratch = {}, {}
        ip = 0
        for s in self.subsystems:
            self.u_scratch[s.name] = (ip, ip + max(s.n_u, 1))
            ip += max(s.n_u, 1)
            self.v_scratch[s.name] = (ip, ip + max(s.n_v, 1))
            ip += max(s.n_v, 1)
        self.n_scratch = ip
        self.bounds_at = ip
        ip += len(self.subsystems) + 1
        ix = iv = 0
        for s in self.subsystems:
            self.x_slices[s.name] = (ix, ix + s.n_x)
            self.p_slices[s.name] = (ip, ip + s.params.size)
            self.v_slices[s.name] = (iv, iv + s.n_v)
            ix, ip, iv = ix + s.n_x, ip + s.params.size, iv + s.n_v
        self.n_x, self.n_p, self.n_v = ix, ip, iv
        self.state_names = tuple(f"{s.name}.{n}" for s in self.subsystems for n in s.states)
        self.output_names = tuple(f"{s.name}.{n}" for s in self.subsystems for n in s.outputs)
        self.units = {f"{s.name}.{n}": s.units.get(n, "") for s in self.subsystems
                      for n in (*s.states, *s.outputs, *s.inputs)}
        self.quadrature = tuple(f"{s.name}.{n}" for s in self.subsystems for n in s.quadrature)
        self.event_names, self.event_messages, self.e_slices = [], [], {}
        ie = 0
        for s in self.subsystems:
            if s.events_fn is not None and s.event_names:
                self.e_slices[s.name] = (ie, ie + len(s.event_names))
                ie += len(s.event_names)
                self.event_names += [f"{s.name}.{e}" for e in s.event_names]
                self.event_messages += list(s.event_messages)
        self.n_events = ie

    def _output_order(self) -> list[str]:
        """Subsystems ordered so that feedthrough inputs are computed first."""
        deps = {s.name: {self.source_of[(s.name, i)][0] for i in s.feedthrough} - {self.name}
                for s in self.subsystems}
        order, done, visiting = [], set(), []

        def visit(n):
            if n in done:
                return
            if n in visiting:
                loop = visiting[visiting.index(n):] + [n]
                raise ModelError("algebraic loop through direct feedthrough: " + " -> ".join(loop))
            visiting.append(n)
            for d in sorted(deps[n]):
                visit(d)
            visiting.pop()
            done.add(n)
            order.append(n)

        for s in self.subsystems:
            visit(s.name)
        return order

    def _schedule(self) -> list[tuple[str, tuple[str, ...] | None]]:
        """The calls of the members' ``outputs``, in order: (member, the outputs that
        are final after the call, or None for all of them).

        One call per member in feedthrough order where the members' feedthrough
        graph has no cycle; otherwise the order is found output by output
        (``Subsystem.depends``), and a member whose outputs feed a member that feeds
        it back is called once per pass, each call making final the outputs whose
        inputs are known by then. A cycle through the outputs themselves is an
        algebraic loop and is refused."""
        try:
            return [(n, None) for n in self._output_order()]
        except ModelError as exc:
            loop = exc
        final: set[tuple[str, str]] = set()
        pending = {s.name: list(s.outputs) for s in self.subsystems}
        calls = []
        while any(pending.values()):
            progress = False
            for s in self.subsystems:
                ready = tuple(o for o in pending[s.name]
                              if all(self._known(s.name, i, final) for i in s.depends.get(o, s.feedthrough)))
                if ready:
                    calls.append((s.name, ready))
                    final |= {(s.name, o) for o in ready}
                    pending[s.name] = [o for o in pending[s.name] if o not in ready]
                    progress = True
            if not progress:
                stuck = ", ".join(f"{n}.{o}" for n, outs in pending.items() for o in outs)
                raise ModelError(f"{loop}; output by output the loop remains: none of {stuck} can be "
                                 "computed before the others")
        return calls

    def _known(self, sub: str, inp: str, final: set) -> bool:
        """Whether input ``inp`` of ``sub`` is final given the final outputs ``final``."""
        src, pos = self.source_of[(sub, inp)]
        return src == self.name or (src, self.by_name[src].outputs[pos]) in final

    # --- code generation -----------------------------------------------------
    def _imports(self) -> list[str]:
        L = ["# generated by evcosim.coupling.tight; do not edit", "import numpy as np",
             "from numba import njit"]
        for k, s in enumerate(self.subsystems):
            for fn, alias in ((s.derivatives, f"_d{k}"), (s.outputs_fn, f"_o{k}")):
                L.append(f"from {_module_of(fn)} import {_name_of(fn)} as {alias}")
            if s.name in self.e_slices:
                L.append(f"from {_module_of(s.events_fn)} import {_name_of(s.events_fn)} as _e{k}")
            if s.outputs_derivatives_fn is not None:
                fn = s.outputs_derivatives_fn
                L.append(f"from {_module_of(fn)} import {_name_of(fn)} as _b{k}")
        return L

    def _gather(self, s: Subsystem, only=None) -> list[str]:
        """Source copying ``s``'s inputs (those in ``only``; all if None) from the
        outputs, or the assembly's own inputs ``u``, they are connected to."""
        idx = self._index
        out = []
        k = idx[s.name]
        for j, i in enumerate(s.inputs):
            if only is not None and i not in only:
                continue
            src, pos = self.source_of[(s.name, i)]
            out.append(f"    u{k}[{j}] = u[{pos}]" if src == self.name else f"    u{k}[{j}] = v{idx[src]}[{pos}]")
        return out

    def _body(self, with_derivs: bool, out_name: str | None) -> list[str]:
        """Source of one evaluation over the states ``y`` (rates into ``dy``): every
        member's outputs in the order of :meth:`_schedule`, their derivatives last;
        a member whose last call has every input known and that offers a combined
        function computes both at once."""
        idx = self._index
        B = []
        for s in self.subsystems:
            k = idx[s.name]
            ua, ub = self.u_scratch[s.name]
            va, vb = self.v_scratch[s.name]
            B.append(f"    u{k} = p[{ua}:{ub}]")
            B.append(f"    v{k} = p[{va}:{vb}]")
            B.append("    q{} = p[{}:{}]".format(k, *self._bounds(k)))
        final, combined = set(), set()
        gathered = {s.name: set() for s in self.subsystems}   # inputs already at their final values
        last = {name: i for i, (name, _) in enumerate(self._calls)}
        for c, (name, outs) in enumerate(self._calls):
            s = self.by_name[name]
            k = idx[name]
            a, b = self.x_slices[name]
            known = {i for i in s.inputs if self._known(name, i, final)}
            if with_derivs and last[name] == c and len(known) == s.n_u and s.outputs_derivatives_fn is not None:
                B += self._gather(s)
                B.append(f"    _b{k}(t, y[{a}:{b}], u{k}, q{k}, v{k}, dy[{a}:{b}])")
                combined.add(name)
            else:
                take = set(s.feedthrough) if outs is None else set(s.feedthrough) & known
                B += self._gather(s, only=take - gathered[name])
                gathered[name] |= take
                B.append(f"    _o{k}(t, y[{a}:{b}], u{k}, q{k}, v{k})")
            final |= {(name, o) for o in (s.outputs if outs is None else outs)}
        if out_name:
            for s in self.subsystems:
                k = idx[s.name]
                a, b = self.v_slices[s.name]
                if s.n_v:
                    B.append(f"    {out_name}[{a}:{b}] = v{k}[:{s.n_v}]")
        if with_derivs:
            for s in self.subsystems:
                if s.name not in combined:
                    B += self._gather(s, only=set(s.inputs) - gathered[s.name])
            for s in self.subsystems:
                if s.name in combined:
                    continue
                k = idx[s.name]
                a, b = self.x_slices[s.name]
                B.append(f"    _d{k}(t, y[{a}:{b}], u{k}, q{k}, dy[{a}:{b}])")
        return B

    def _events_body(self) -> list[str]:
        idx = self._index
        B = self._body(False, None)
        for s in self.subsystems:
            if s.name in self.e_slices:
                k = idx[s.name]
                a, b = self.x_slices[s.name]
                ea, eb = self.e_slices[s.name]
                B += self._gather(s) + [f"    _e{k}(t, y[{a}:{b}], u{k}, q{k}, g[{ea}:{eb}])"]
        return B + ["    return"]

    def source(self) -> str:
        """Python source of the generated module (rhs, outputs, events)."""
        L = self._imports()
        body = self._body
        L += ["", "@njit(cache=True)", "def rhs(t, y, p, dy):"] + body(True, None)
        L += ["", "@njit(cache=True)", "def outputs(t, y, p, out):"] + body(False, "out")
        L += ["", "@njit(cache=True)", "def events(t, y, p, g):"] + self._events_body()
        L += ["",
              "@njit(cache=True)",
              "def series(ts, ys, p, out, dout):",
              "    # rhs leaves every subsystem's outputs in the scratch area: one pass",
              "    for i in range(ts.size):",
              "        rhs(ts[i], ys[i], p, dout[i])"]
        for s_ in self.subsystems:
            if s_.n_v:
                a, b = self.v_slices[s_.name]
                va, _ = self.v_scratch[s_.name]
                L.append(f"        out[i, {a}:{b}] = p[{va}:{va + s_.n_v}]")
        L += self._projection_source(self._index)
        L.append("")
        return "\n".join(L)

    def subsystem_source(self, exposed: list[tuple[str, int]]) -> str:
        """Python source of the assembly as one subsystem: ``derivatives``,
        ``outputs``, ``outputs_derivatives`` and ``events`` of the
        :class:`~evcosim.subsystem.Subsystem` signature over the members' stacked
        states, the assembly's inputs ``u`` and its packed parameters; ``exposed``
        lists the (member, output index) of each of its outputs."""
        idx = self._index
        expose = [f"    v[{i}] = v{idx[m]}[{pos}]" for i, (m, pos) in enumerate(exposed)]
        L = self._imports()
        # compiled without reference counting (the members are inlined into them and
        # allocate nothing): counting the views of y and p that each member call takes
        # cost six times the members' own arithmetic
        jit = '@njit(cache=True, _nrt=False)'
        L += ["", jit, "def derivatives(t, y, u, p, dy):"] + self._body(True, None)
        L += ["", jit, "def outputs(t, y, u, p, v):"] + self._body(False, None) + expose
        L += ["", jit, "def outputs_derivatives(t, y, u, p, v, dy):"] + self._body(True, None) + expose
        L += ["", jit, "def events(t, y, u, p, g):"] + self._events_body()
        return "\n".join(L + [""])

    def as_subsystem(self, outputs: dict[str, str], *, meta: dict | None = None) -> Subsystem:
        """The assembly as one :class:`~evcosim.subsystem.Subsystem` named
        :attr:`name` with the inputs :attr:`inputs`: a component layout that other
        assemblies, the weak master and the FMU export treat like any subsystem.

        ``outputs`` maps each output's name to the member output ("member.output")
        it is. A member's state keeps its name unless another member has a state of
        that name; it is then "member.state". Feedthrough and ``depends`` follow from
        the members'; quadratures, tolerances, events (named like the states) and
        the energy audit's terms (``meta["energy"]``, their signals renamed) are the
        members', in member order; ``meta`` adds to its report values."""
        if not self.name:
            raise ModelError("an assembly used as a subsystem needs a name")
        if self.projecting:
            raise ModelError(f"assembly {self.name!r}: members with a block projection cannot be composed")
        exposed, dep = [], {}
        for o, sig in outputs.items():
            m, so = _split(sig)
            if m not in self.by_name or so not in self.by_name[m].outputs:
                raise ModelError(f"assembly {self.name!r}: output {o!r} is {sig!r}, which no member has")
            exposed.append((m, self.by_name[m].outputs.index(so)))
            dep[o] = self._inputs_reached(m, so)

        def renamed(kind):
            names = [n for s in self.subsystems for n in getattr(s, kind)]
            return {(s.name, n): n if names.count(n) == 1 else f"{s.name}.{n}"
                    for s in self.subsystems for n in getattr(s, kind)}

        st, ev = renamed("states"), renamed("event_names")
        mod = load_generated(self.subsystem_source(exposed))
        feed = tuple(i for i in self.inputs if any(i in d for d in dep.values()))
        energy, actions = [], {}
        for s in self.subsystems:
            for label, kind, sig, sign in s.meta.get("energy", ()):
                energy.append((label, kind, st[(s.name, sig)] if kind == "state" else outputs_of(outputs, s.name, sig),
                               sign))
            for e, act in s.meta.get("event_actions", {}).items():
                actions[ev[(s.name, e)]] = act
        u = {}
        for s in self.subsystems:
            for n in s.states:
                u.setdefault(st[(s.name, n)], s.units.get(n, ""))
        for o, (m, pos) in zip(outputs, exposed):
            u.setdefault(o, self.by_name[m].units.get(self.by_name[m].outputs[pos], ""))
        return Subsystem(
            name=self.name, states=tuple(st.values()), inputs=self.inputs, outputs=tuple(outputs), units=u,
            params=self.params, x0=self.x0, derivatives=mod.derivatives, outputs_fn=mod.outputs,
            outputs_derivatives_fn=mod.outputs_derivatives, feedthrough=feed,
            depends={o: tuple(i for i in self.inputs if i in d) for o, d in dep.items() if set(d) != set(feed)},
            quadrature=tuple(st[(s.name, q)] for s in self.subsystems for q in s.quadrature),
            events_fn=mod.events if self.n_events else None, event_names=tuple(ev.values()),
            event_messages=tuple(m for s in self.subsystems for m in s.event_messages),
            atol=self.atol, lightly_damped=any(s.lightly_damped for s in self.subsystems),
            meta={**(meta or {}), "energy": tuple(energy), "event_actions": actions,
                  "members": tuple(s.name for s in self.subsystems)})

    def _inputs_reached(self, member: str, output: str, seen=None) -> set[str]:
        """The assembly's inputs that ``member.output`` depends on, through the members."""
        seen = set() if seen is None else seen
        if (member, output) in seen:
            return set()
        seen.add((member, output))
        s = self.by_name[member]
        out = set()
        for i in s.depends.get(output, s.feedthrough):
            src, pos = self.source_of[(member, i)]
            if src == self.name:
                out.add(self.inputs[pos])
            else:
                out |= self._inputs_reached(src, self.by_name[src].outputs[pos], seen)
        return out

    def _bounds(self, k: int) -> tuple[str, str]:
        """Source of the run-time bounds (start, stop) in p of member k's parameter block."""
        return f"int(p[{self.bounds_at + k}])", f"int(p[{self.bounds_at + k + 1}])"

    @property
    def projecting(self) -> list[Subsystem]:
        """The members that offer a block projection (``Subsystem.block_projection``)."""
        return [s for s in self.subsystems if s.block_projection is not None]

    def _projection_source(self, idx) -> list[str]:
        """``projection`` (the ``OdeProblem.projection`` signature) applying each
        projecting member's block projection to its slice of y, its parameter block
        read from the bounds in p at run time; nothing without such a member, so the
        source of every other assembly is unchanged."""
        if not self.projecting:
            return []
        imp = [f"from {_module_of(s.block_projection)} import {_name_of(s.block_projection)} as _j{idx[s.name]}"
               for s in self.projecting]
        L = imp + ["", "@njit(cache=True)", "def projection(t, y, p, tol, corr, err, with_err):",
             "    for i in range(corr.size):",
             "        corr[i] = 0.0"]
        for s in self.projecting:
            k = idx[s.name]
            a, b = self.x_slices[s.name]
            L += ["    pa, pb = {}, {}".format(*self._bounds(k)),
                  f"    f = _j{k}(t, y[{a}:{b}], p[pa:pb], tol, corr[{a}:{b}], err[{a}:{b}], with_err, "
                  f"0, {b - a}, 0, pb - pa)",
                  "    if f != 0:",
                  "        return f"]
        L.append("    return 0")
        return L

    def module(self) -> ModuleType:
        """The generated module, written to the cache folder once and imported."""
        if self._module is None:
            self._module = load_generated(self.source())
        return self._module

    # --- problems ------------------------------------------------------------
    @property
    def params(self) -> np.ndarray:
        """The signal scratch area, the bounds of the parameter blocks (as floats)
        and the packed parameters of all subsystems, shape (n_p,).

        The generated functions write exchanged inputs and outputs into the scratch
        area; nothing reads it before writing, so sharing one ``p`` across calls is
        safe, but concurrent calls need a ``p`` each."""
        bounds = [self.p_slices[s.name][0] for s in self.subsystems] + [self.n_p]
        return np.concatenate([np.zeros(self.n_scratch), np.asarray(bounds, float)]
                              + [s.params for s in self.subsystems])

    @property
    def x0(self) -> np.ndarray:
        return np.concatenate([s.x0 for s in self.subsystems])

    @property
    def atol(self) -> np.ndarray:
        return np.concatenate([s.atol for s in self.subsystems])

    def integration_params(self, p=None) -> np.ndarray:
        """``p`` (default :attr:`params`) with every member's report flag at 0 (see
        ``Subsystem.report_flag``): the parameters to integrate with."""
        p = self.params if p is None else p
        for s in self.subsystems:
            if s.report_flag >= 0:
                p[self.p_slices[s.name][0] + s.report_flag] = 0.0
        return p

    def problem(self, t0: float = 0.0, y0=None, p=None, project=None, reports: bool = False) -> OdeProblem:
        """The assembled problem; without ``reports`` its members skip the outputs only
        reports read (``Subsystem.report_flag``): for runs whose outputs are taken from
        :meth:`series` afterwards, not from the integration's own evaluations."""
        m = self.module()
        p = self.params if p is None else p
        prob = OdeProblem(rhs=m.rhs, p=p if reports else self.integration_params(p),
                          y0=self.x0 if y0 is None else y0, t0=t0,
                          events=m.events if self.n_events else None,
                          event_names=tuple(self.event_names),
                          event_messages=tuple(self.event_messages),
                          atol=self.atol, state_names=self.state_names, project=project,
                          quadrature=tuple(self.state_names.index(q) for q in self.quadrature),
                          lightly_damped=any(s.lightly_damped for s in self.subsystems))
        if any(s.dq_scale is not None for s in self.subsystems):
            # members without scales of their own: 1e4 times their absolute tolerances
            prob.dq_scale = np.concatenate([np.asarray(s.dq_scale, float) if s.dq_scale is not None
                                            else 1e4 * s.atol for s in self.subsystems])
        if self.projecting:   # CVODE's projection onto the members' constraints
            prob.projection = m.projection
            prob.projection_tol = min(s.projection_tol for s in self.projecting)
        return prob

    def series(self, t: np.ndarray, y: np.ndarray, p=None) -> tuple[np.ndarray, np.ndarray]:
        """Stacked outputs (m, n_v) and dy/dt (m, n_x) at each row of (t, y), in one pass."""
        out = np.zeros((t.size, max(self.n_v, 1)))
        dout = np.zeros((t.size, self.n_x))
        p = self.params if p is None else p.copy()   # params is a fresh array each time
        for s in self.subsystems:   # every output, for the reports
            if s.report_flag >= 0:
                p[self.p_slices[s.name][0] + s.report_flag] = 1.0
        self.module().series(np.ascontiguousarray(t, float), np.ascontiguousarray(y, float), p, out, dout)
        return out[:, :self.n_v], dout


def outputs_of(outputs: dict[str, str], member: str, signal: str) -> str:
    """The name under which a composed assembly shows ``member.signal`` (see
    :meth:`Assembly.as_subsystem`)."""
    for o, sig in outputs.items():
        if sig == f"{member}.{signal}":
            return o
    raise ModelError(f"the energy audit reads {member}.{signal}, which the assembly does not show as an output")


def _module_of(fn) -> str:
    py = getattr(fn, "py_func", fn)
    return py.__module__


def _name_of(fn) -> str:
    py = getattr(fn, "py_func", fn)
    if "<locals>" in py.__qualname__:
        raise ModelError(f"compiled function {py.__qualname__} must be defined at module level")
    return py.__name__


def load_generated(source: str) -> ModuleType:
    """Write ``source`` to the cache folder under its hash (once) and import it."""
    digest = hashlib.sha1(source.encode()).hexdigest()[:16]
    name = f"evcosim_gen_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    path = generated_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)  # atomic: concurrent processes never see half a file
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def standalone(sub: Subsystem, t, inputs) -> Assembly:
    """``sub`` on its own, its inputs following a recorded history.

    ``t`` (m,) [s] and ``inputs`` (m, n_u) in the order of ``sub.inputs``, linearly
    interpolated (held after the last time). The subsystem object is used
    unchanged; the history comes from a stateless table source.
    """
    from ..signals import table_source
    inputs = np.asarray(inputs, float).reshape(len(t), -1)
    if inputs.shape[1] != sub.n_u:
        raise ModelError(f"{sub.name}: {inputs.shape[1]} input columns for inputs {sub.inputs}")
    src = table_source("inputs", t, inputs, sub.inputs)
    return Assembly([src, sub], [(f"inputs.{i}", f"{sub.name}.{i}") for i in sub.inputs])

"""The connection graph of a co-simulation: direct feedthrough, algebraic loops and
the Gauss-Seidel order.

Nodes are the units' inputs and outputs; a connection joins an output to an input,
a feedthrough pair (input, output) of a unit joins them inside it. A cycle in this
graph is an algebraic loop: the coupled outputs must satisfy an implicit equation
at every instant. A non-iterative scheme then solves it by a one-step-delayed
fixed-point iteration, which is zero-stable only when the loop gain is below one
(Kübler & Schiehlen 2000; Arnold, CISM 507 ch. 4); the remedy is the iterated
scheme.
"""

from __future__ import annotations


def signal_graph(units, links) -> dict:
    """Adjacency over ("unit", "in"|"out", signal) nodes.

    ``links`` are (source unit, output, target unit, input) tuples."""
    adj: dict = {}
    for su, so, tu, ti in links:
        adj.setdefault((su, "out", so), []).append((tu, "in", ti))
    for u in units:
        for i, o in getattr(u, "feedthrough", ()):
            adj.setdefault((u.name, "in", i), []).append((u.name, "out", o))
    return adj


def algebraic_loops(units, links) -> list[list[str]]:
    """Every elementary cycle found by depth-first search (one per back edge),
    written as signal names ``["a.y", "b.u", "b.v", "a.w", "a.y"]``."""
    adj = signal_graph(units, links)
    loops, state, path, seen_keys = [], {}, [], set()

    def name(node):
        return f"{node[0]}.{node[2]}"

    def visit(node):
        state[node] = 1
        path.append(node)
        for nxt in adj.get(node, ()):
            if state.get(nxt) == 1:
                cyc = path[path.index(nxt):] + [nxt]
                key = frozenset(cyc)
                if key not in seen_keys:
                    seen_keys.add(key)
                    loops.append([name(n) for n in cyc])
            elif state.get(nxt) is None:
                visit(nxt)
        path.pop()
        state[node] = 2

    for node in list(adj):
        if state.get(node) is None:
            visit(node)
    return loops


def gauss_seidel_order(units, links) -> list[str]:
    """Units ordered so that a unit whose outputs depend directly (feedthrough) on
    another unit's outputs is stepped after it; ties keep the given order. With an
    algebraic loop the given order is returned."""
    names = [u.name for u in units]
    ft = {u.name: {i for i, _ in getattr(u, "feedthrough", ())} for u in units}
    deps = {n: set() for n in names}
    for su, so, tu, ti in links:
        if ti in ft[tu] and su != tu:
            deps[tu].add(su)
    order, done = [], set()
    while len(order) < len(names):
        ready = [n for n in names if n not in done and deps[n] <= done]
        if not ready:
            return names
        order.append(ready[0])
        done.add(ready[0])
    return order

"""The result of a run: time series of every state and output, a summary of key
figures, the energy audit and the solver's statistics.

Columns are named ``subsystem.signal`` (``powertrain.Ia``, ``vehicle.speed_kmh``)
with units in ``Result.units``; the vehicle's acceleration ``<vehicle>.a_x`` is
added from the assembled right-hand side. Summary keys carry their unit as suffix
and are listed in the manual (Results and figures).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..solvers.base import SolveResult
from .audit import energy_audit


@dataclass
class Result:
    """One run.

    t : (m,) s; columns : name -> (m,) array; units : name -> unit string;
    summary : JSON-ready dict; solve : the solver's record; status : "success",
    "stopped" (a configured stop event), "error" (a physical limit) or "failed"
    (the solver); message : why it ended early.
    """

    t: np.ndarray
    columns: dict
    units: dict
    summary: dict
    solve: SolveResult
    status: str
    message: str = ""
    model: object = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.status in ("success", "stopped")

    def __getitem__(self, name: str) -> np.ndarray:
        """A column by name; ``"time_s"`` is the time, as in the written table."""
        if name == "time_s":
            return self.t
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; the columns are time_s, {', '.join(self.columns)}") from None

    def __contains__(self, name) -> bool:
        return name == "time_s" or name in self.columns

    def keys(self) -> list[str]:
        """Column names of the written table: ``time_s``, then every column."""
        return ["time_s", *self.columns]

    def write(self, outdir, format: str = "parquet"):
        """Write the time series (``"parquet"`` or ``"csv"``) and ``summary.json`` to the
        folder ``outdir`` as ``evcosim run`` does; returns the folder's Path."""
        from .writer import write_result
        return write_result(self, outdir, format)

    def to_arrow(self):
        """A pyarrow Table with ``time_s`` and every column (units in the field metadata)."""
        import pyarrow as pa
        fields = [pa.field("time_s", pa.float64(), metadata={"unit": "s"})]
        arrays = [pa.array(self.t)]
        for k, col in self.columns.items():
            fields.append(pa.field(k, pa.float64(), metadata={"unit": self.units.get(k, "")}))
            arrays.append(pa.array(col))
        return pa.Table.from_arrays(arrays, schema=pa.schema(fields))

    def raise_for_status(self):
        """Raise the matching EvcosimError when the run did not end as asked."""
        from ..errors import PhysicalLimitError, SolverError
        if self.status == "error":
            raise PhysicalLimitError(self.message)
        if self.status == "failed":
            raise SolverError(self.message, t=self.solve.t_reached, h=self.solve.h_last, partial=self)
        return self


def _first_crossing(t, x, level):
    idx = np.nonzero(x >= level)[0]
    if idx.size == 0:
        return None
    i = idx[0]
    if i == 0:
        return float(t[0])
    # linear interpolation between the bracketing samples
    return float(t[i - 1] + (level - x[i - 1]) * (t[i] - t[i - 1]) / (x[i] - x[i - 1]))


def build_columns(model, sol: SolveResult):
    """(columns, units) from the solver's states at the output times."""
    asm = model.assembly
    y = sol.y
    v, dy = asm.series(sol.t, y)
    cols, units = {}, {}
    for j, n in enumerate(asm.state_names):
        cols[n] = y[:, j]
        units[n] = asm.units.get(n, "")
    for j, n in enumerate(asm.output_names):
        if n in cols:       # an output that repeats a state keeps one column
            continue
        cols[n] = v[:, j]
        units[n] = asm.units.get(n, "")
    for s in asm.subsystems:
        derived = s.meta.get("derived")
        if derived is None:
            continue
        a, b = asm.x_slices[s.name]
        for n, col in derived(y[:, a:b], dy[:, a:b], s.states, s.params).items():
            cols[f"{s.name}.{n}"] = col
            units[f"{s.name}.{n}"] = s.units.get(n, "")
    veh = model.roles.get("vehicle")
    if veh and y.shape[0] and f"{veh}.V" in asm.state_names:
        cols[f"{veh}.a_x"] = dy[:, asm.state_names.index(f"{veh}.V")]
        units[f"{veh}.a_x"] = "m/s^2"
    return cols, units, v


def summarise(model, sol: SolveResult, cols: dict, v: np.ndarray, wall_time_s: float, status: str,
              message: str) -> dict:
    """Key figures, audit, settings and statistics of a run (JSON-ready); a 3D car
    run adds the handling figures (:func:`handling_figures`)."""
    asm = model.assembly
    t = sol.t
    if model.figures is not None:   # a component on its own
        figures = model.figures(t, cols) if t.size else {}
    else:
        figures = _vehicle_figures(model, t, cols)
    audit = energy_audit(asm, sol.y, v) if t.size else {}
    sc = model.scenario
    return dict(
        evcosim_version=__version__,
        scenario=dict(name=model.config["scenario"]["name"], source=sc.source, overrides=sc.overrides,
                      cycle=model.cycle.name if model.cycle is not None else None,
                      **({"manoeuvre": manoeuvre_of(model.config)[0]} if "steering" in model.config else {})),
        status=status, message=message, warnings=[], t_end_s=model.t_end, t_reached_s=float(sol.t_reached),
        figures=figures,
        energy_audit=audit,
        solver=dict(method=sol.solver, status=sol.status, message=sol.message, **sol.stats.as_dict()),
        wall_time_s=wall_time_s,
        parameters=model.config,
        layout="; ".join(f"{s.name}: {s.meta['layout']}" for s in asm.subsystems if "layout" in s.meta),
        derived_parameters={s.name: {k: v for k, v in s.meta.items()
                                     if k not in ("energy", "event_actions", "layout") and not callable(v)}
                            for s in asm.subsystems},
    )


def _vehicle_figures(model, t, cols) -> dict:
    """The key figures of a vehicle run: powertrain peaks, performance, energy use."""
    pt, veh = model.roles["powertrain"], model.roles["vehicle"]
    c = lambda n: cols[f"{pt}.{n}"]  # noqa: E731
    speed = cols[f"{veh}.V"] * 3.6
    dist = float(cols[f"{veh}.s"][-1] - cols[f"{veh}.s"][0]) if t.size else 0.0
    e_term = float(c("E_term_out")[-1] - c("E_term_in")[-1]) if t.size else 0.0
    e_regen = float(c("E_term_in")[-1]) if t.size else 0.0
    figures = {}
    if t.size:
        figures = dict(
            peak_motor_torque_Nm=float(np.max(np.abs(c("Tm")))),
            peak_motor_power_kW=float(np.max(c("Pm")) / 1e3),
            peak_regen_motor_power_kW=float(max(-np.min(c("Pm")), 0.0) / 1e3),
            peak_battery_power_kW=float(np.max(c("P_batt")) / 1e3),
            **({"peak_armature_current_A": float(np.max(np.abs(c("Ia"))))} if f"{pt}.Ia" in cols else
               {"peak_stator_current_A": float(np.max(np.hypot(c("id"), c("iq"))))} if f"{pt}.id" in cols else {}),
            peak_battery_current_A=float(np.max(np.abs(c("I_batt")))),
            battery_voltage_min_V=float(np.min(c("U_batt"))),
            battery_voltage_max_V=float(np.max(c("U_batt"))),
            soc_initial=float(c("SOC")[0]),
            soc_final=float(c("SOC")[-1]),
            distance_km=dist / 1e3,
            top_speed_kmh=float(np.max(speed)),
            t_0_50kmh_s=_first_crossing(t, speed, 50.0),
            t_0_100kmh_s=_first_crossing(t, speed, 100.0),
            battery_energy_net_kWh=e_term / 3.6e6,
            energy_use_Wh_per_km=(e_term / 3600.0) / (dist / 1e3) if dist > 1.0 else None,
            regenerated_energy_kWh=e_regen / 3.6e6,
        )
        if model.cycle is not None:
            err = speed - cols["driver.v_target"] * 3.6
            figures.update(tracking_rms_kmh=float(np.sqrt(np.mean(err ** 2))),
                           tracking_max_abs_kmh=float(np.max(np.abs(err))),
                           tracking_share_outside_2kmh=float(np.mean(np.abs(err) > 2.0)))
        if model.cycle is not None and model.cycle.segments:
            figures.update(sequence_figures(model, t, cols))
        figures.update(handling_figures(model, t, cols))
    return figures


#: the range ends where the car falls this far below the trace for this long
TRACE_LOSS_KMH, TRACE_LOSS_S = 5.0, 5.0


def trace_lost_at(t, speed_kmh, target_kmh) -> float | None:
    """The first time [s] the car has been more than ``TRACE_LOSS_KMH`` below the
    trace for ``TRACE_LOSS_S`` on end, or None."""
    below = np.flatnonzero(speed_kmh < target_kmh - TRACE_LOSS_KMH)
    if not below.size:
        return None
    # the runs of consecutive samples below the trace: their first and last samples
    cut = np.flatnonzero(np.diff(below) > 1)
    first, last = below[np.r_[0, cut + 1]], below[np.r_[cut, below.size - 1]]
    long = np.flatnonzero(t[last] - t[first] >= TRACE_LOSS_S)
    if not long.size:
        return None
    i0 = first[long[0]]
    return float(t[i0 + np.searchsorted(t[i0:], t[i0] + TRACE_LOSS_S)])


def sequence_figures(model, t, cols) -> dict:
    """Of a run over cycles back to back (``Cycle.segments``): each cycle driven, with
    its distance, energy use at the battery's terminals and the SOC at its end (a
    cycle the run stopped in is marked unfinished); the range [km], the distance
    driven when the pack reached its lower SOC limit or, earlier, when the car could
    no longer follow the trace (``trace_lost_at``), None if neither happened; and
    which of the two ended it (``range_end``)."""
    pt, veh = model.roles["powertrain"], model.roles["vehicle"]
    s, soc = cols[f"{veh}.s"], cols[f"{pt}.SOC"]
    e = cols[f"{pt}.E_term_out"] - cols[f"{pt}.E_term_in"]
    rows = []
    segs = model.cycle.segments
    for k, (name, t0, t1) in enumerate(segs):
        if t0 >= t[-1]:
            break
        # a cycle's books run to the next one's start: the step at rest between them is its
        t_next = segs[k + 1][1] if k + 1 < len(segs) else t1
        i0, i1 = int(np.searchsorted(t, t0)), int(np.searchsorted(t, min(t_next, t[-1]), side="right")) - 1
        dist = float(s[i1] - s[i0])
        rows.append(dict(cycle=name, finished=bool(t1 <= t[-1] + 1e-9), distance_km=dist / 1e3,
                         energy_use_Wh_per_km=float(e[i1] - e[i0]) / 3.6 / dist if dist > 1.0 else None,
                         soc_end=float(soc[i1])))
    b = model.config["battery"]
    lost = trace_lost_at(t, cols[f"{veh}.V"] * 3.6, cols[f"{model.roles['driver']}.v_target"] * 3.6)
    if lost is not None:
        end, dist = "trace", float(np.interp(lost, t, s) - s[0])
    elif soc[-1] <= b["soc_min"] + 1e-6:
        end, dist = "soc_min", float(s[-1] - s[0])
    else:
        end, dist = None, None
    return dict(cycles_driven=rows, range_km=dist / 1e3 if dist is not None else None, range_end=end)


# -- handling figures of the 3D car -------------------------------------------------

def _wheelbase(cfg) -> float:
    """Wheelbase [m] of the scenario's car file (from its wheel centres)."""
    from ..vehicle.car3d import load_car, static_checks
    return float(static_checks(load_car(cfg["car"]["file"]))["wheelbase_m"])


def _lane_change_opts(cfg) -> dict:
    """The course's centre line up to the end of its last gate (the exit lane, the
    end line at its end): the lane-change offset is taken where the car leaves the
    course, not at the end of the driver's run-out."""
    from ..drivers import steering
    sec = cfg["steering"]
    pts = steering.path_points(sec)
    x_end = steering.iso3888_1_lanes(sec["vehicle_width_m"], sec["path_start_m"])[-1][1]
    last = pts[pts[:, 0] < x_end]
    return dict(path=np.vstack((last, [[x_end, last[-1, 1]]])))


def _constant_radius_opts(cfg) -> dict:
    return dict(wheelbase_m=_wheelbase(cfg))


MANOEUVRES = {
    ("sine_with_dwell", "straight"): ("sine-with-dwell", lambda cfg: {}),
    ("path", "iso3888_1"): ("double-lane-change", _lane_change_opts),
    ("path", "circle"): ("constant-radius", _constant_radius_opts),
}
"""The manoeuvre a car run drives, by its steering: (steering.law, steering.path) ->
(the manoeuvre's name in :data:`evcosim.results.handling.MANOEUVRES`, options(cfg) ->
the keyword arguments of :func:`~evcosim.results.handling.handling_summary`). The laws
of time keep the default path "straight" (another is refused: they do not read it)."""


def manoeuvre_of(cfg) -> tuple:
    """(name or None, options(cfg)) of the manoeuvre a run's steering drives."""
    sec = cfg.get("steering")
    if sec is None:
        return None, lambda cfg: {}
    return MANOEUVRES.get((sec["law"], sec["path"]), (None, lambda cfg: {}))


def handling_figures(model, t, cols) -> dict:
    """The handling summary (:func:`evcosim.results.handling.handling_summary`) of a
    run with a steering section (the 3D car), with the manoeuvre its steering drives
    (:data:`MANOEUVRES`); {} for the other vehicle models."""
    from .handling import handling_summary
    if "steering" not in model.config:
        return {}
    name, opts = manoeuvre_of(model.config)
    return handling_summary(t, cols, vehicle=model.roles["vehicle"], manoeuvre=name, **opts(model.config))

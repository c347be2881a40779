"""The Ride panel's charts and tables for a 3-D ride (``formulation: complete``).

What an engineer reads in a 3-D ride: each slipper's vertical and lateral force with its peak
marked (the study's ``peak_vertical_*`` and ``peak_lateral_*`` arrays), the chosen slipper against
its railhead — vertical travel in the vertical gap, sideways travel in the side clearance, and the
contact state of each — the cg's sway, heave, roll, pitch and yaw (the ride's least-squares
summary of the slipper motions), the fixed-interface modal accelerations, and any grid's
acceleration in g (u = T η̈). Every time chart carries the 3-D view's time cursor.
"""

from __future__ import annotations

import numpy as np

from solver.ride.kernel import W_RAIL, W_STATE
from solver.ride.spatial.results import contact_names, history_columns, history_table, rigid_extremes
from web import charts
from web.history_charts import history_words, with_comparison

STATE_WORDS = {
    "vertical": "−1 on top of the railhead · 0 free in the gap · +1 lip under the railhead",
    "lateral": "−1 bearing, moved toward −y (right) · 0 free in the side clearance · +1 bearing, moved toward +y",
}
ROTATION_SCALE = 1e3  # rad → mrad: the cg's rotations are fractions of a milliradian
KINDS = ("vertical", "lateral", "resultant")


def archive_difference(rp, arrays: dict, slippers: list[str], r: int) -> float:
    """Largest |difference| between the replay's peaks (vertical, lateral, resultant) and the archive's."""
    ens = rp.result.ensemble
    order = [ens.slipper_names.index(s) for s in slippers]
    worst = 0.0
    for kind, name in (("resultant", "peak_force"), ("vertical", "peak_vertical_force"),
                       ("lateral", "peak_lateral_force")):  # fmt: skip
        if name in arrays:
            worst = max(worst, float(np.max(np.abs(ens.peak_force(kind)[0, order] - arrays[name][r]))))
    return worst


def peak(rp, kind: str, name: str) -> tuple[float, float]:
    """(|F|, time) of slipper ``name``'s ``kind`` peak."""
    ens = rp.result.ensemble
    s = ens.slipper_names.index(name)
    return float(ens.peak_force(kind)[0, s]), float(ens.peak_time(kind)[0, s])


def instants(rp) -> dict[str, float]:
    """The "go to" list: the largest resultant peak first, then each slipper's vertical and lateral peak."""
    names = charts.slipper_order(rp.result.ensemble.slipper_names)
    best = max(names, key=lambda n: peak(rp, "resultant", n)[0])
    force = rp.units.force
    f, t = peak(rp, "resultant", best)
    out = {f"largest peak: {best} |F| = {f:,.0f} {force} at {t:.4f} s": t}
    for n in names:
        for kind in ("vertical", "lateral"):
            f, t = peak(rp, kind, n)
            if f > 0:
                out[f"{n} {kind} peak {f:,.0f} {force} at {t:.4f} s"] = t
    return out


def status_words(rp) -> str:
    ens = rp.result.ensemble
    return f"3-D ride (formulation: complete), {history_words(len(rp.history.t))}, h = {ens.step:.3g} s"


# ---- charts (each takes the Ride panel, the replay and the time cursor's sample)


def draw_forces(panel, rp, cursor: float) -> None:
    h = rp.history
    ens = rp.result.ensemble
    names = charts.slipper_order(ens.slipper_names)
    force = rp.units.force
    other = panel.compared()
    for kind, chart, symbol, sign in (
        ("vertical", panel.forces, "F_z", "+ pushes the sled up"),
        ("lateral", panel.lateral, "F_y", "+ pushes the sled toward +y, left"),
    ):
        f = rp.result.slipper_forces(kind)
        columns = [[s.name for s in rp.system.slippers].index(n) for n in names]
        data, series = [h.t], [charts.x_series("t [s]")]
        for j, name in enumerate(names):
            top, when = peak(rp, kind, name)
            data.append(f[:, columns[j]])  # every step: its largest |F| is the peak, bit for bit
            label = f"{name} (peak |{symbol}| {top:,.0f} at {when:.4f} s)" if top > 0 else f"{name} (no {kind} contact)"
            line = charts.line(label, charts.color(name))
            series.append(charts.marked(line, [charts.nearest_index(h.t, when)]) if top > 0 else line)
        if other is not None:
            label, o = other
            f_o = o.result.slipper_forces(kind)
            columns = [f_o[:, [s.name for s in o.system.slippers].index(n)] for n in names]
            with_comparison(data, series, h.t, o.history.t, columns, names, label)
        panel._set(chart, data, series,
                   f"{kind.capitalize()} slipper forces {symbol} [{force}] ({sign}), peaks marked",
                   charts.axes("t [s]", f"{symbol} [{force}]"), charts.scales(), cursor=cursor)  # fmt: skip


def draw_contact(panel, rp, cursor: float) -> None:
    h, system = rp.history, rp.system
    names = [s.name for s in system.slippers]
    name = panel.slipper.value if panel.slipper.value in names else charts.slipper_order(names)[0]
    length = rp.units.length
    _, t_peak = peak(rp, "resultant", name)
    window = (max(t_peak - 0.02, float(h.t[0])), min(t_peak + 0.02, float(h.t[-1])))
    labels = contact_names(system)
    for direction, chart, symbol, what in (
        ("vertical", panel.contact, "u_z", "rail height Y"),
        ("lateral", panel.contact_lateral, "u_y", "rail alignment"),
    ):
        found = [(c, k) for c, k in enumerate(system.contacts) if k.slipper == name and k.direction == direction]
        if not found:
            chart.visible = False
            continue
        c, contact = found[0]
        travel = h.eta[:, contact.dof] + (contact.lever * h.eta[:, contact.roll_dof] if contact.roll_dof >= 0 else 0)
        rail = h.contacts[:, c, W_RAIL]
        data = [h.t, rail, rail + contact.half_gap, rail - contact.half_gap, travel]
        series = [
            charts.x_series("t [s]"),
            charts.line(f"{what} under {name}", "#555555"),
            charts.line("+ half gap", "#aaaaaa", width=1.0, dash=(4, 3)),
            charts.line("− half gap", "#aaaaaa", width=1.0, dash=(4, 3)),
            charts.line(f"slipper travel {symbol} ({labels[c]})", charts.color(name)),
        ]
        for c2, _ in found:
            data.append(h.contacts[:, c2, W_STATE].astype(float))
            series.append(charts.line(f"state {labels[c2]} (right axis)", "#333333", scale="state", width=1.0,
                                      dash=(3, 2)))  # fmt: skip
        panel._set(chart, data, series,
                   f"{name} {direction}: {what}, gap and travel [{length}] around its peak (double-click: whole "
                   f"ride); state: {STATE_WORDS[direction]}",
                   charts.axes("t [s]", f"{symbol} [{length}]", "state", "state"), charts.scales("state"),
                   x_range=window, cursor=cursor)  # fmt: skip


def draw_rigid(panel, rp, cursor: float) -> None:
    h = rp.history
    rb = rp.result.rigid_history()
    L = rp.units.length
    data = [h.t, rb[:, 0], rb[:, 1]]
    series = [charts.x_series("t [s]"), charts.line(f"sway y [{L}]", "#1f77b4"),
              charts.line(f"heave z [{L}]", "#2ca02c")]  # fmt: skip
    panel._set(panel.rigid, data, series, f"cg translation: sway y and heave z [{L}] (rigid part of the slipper motions)",
               charts.axes("t [s]", f"[{L}]"), charts.scales(), cursor=cursor)  # fmt: skip
    data = [h.t] + [ROTATION_SCALE * rb[:, a] for a in (2, 3, 4)]
    series = [charts.x_series("t [s]"), charts.line("roll (about x) [mrad]", "#d62728"),
              charts.line("pitch (about y) [mrad]", "#9467bd"), charts.line("yaw (about z) [mrad]", "#ff7f0e")]  # fmt: skip
    panel._set(panel.rotations, data, series, "cg rotation: roll, pitch and yaw [mrad] (right-handed, x forward, z up)",
               charts.axes("t [s]", "[mrad]"), charts.scales(), cursor=cursor)  # fmt: skip


def draw_modal(panel, rp, cursor: float) -> None:
    h, system = rp.history, rp.system
    L = rp.units.length
    modes = [j for j, n in enumerate(system.coordinates) if n.startswith("mode ")]
    data, series = [h.t], [charts.x_series("t [s]")]
    for i, j in enumerate(modes):
        data.append(h.eta_ddot[:, j])
        hz = system.elastic_frequencies_hz[i] if i < len(system.elastic_frequencies_hz) else float("nan")
        series.append(charts.line(f"q̈ {system.coordinates[j]} ({hz:.0f} Hz)", charts.OTHER_COLORS[i % 6]))
    if len(data) == 1:
        data.append(np.zeros_like(h.t))
        series.append(charts.line("no fixed-interface modes", "#999999"))
    unit = f"{L}·mass^½/s²"
    panel._set(panel.modal, data, series,
               f"Fixed-interface modal accelerations q̈ [{unit}] (mass-normalized shapes, slippers held)",
               charts.axes("t [s]", f"q̈ [{unit}]"), charts.scales(), cursor=cursor)  # fmt: skip


def grid_labels(rp) -> list[str]:
    model = rp.prepared.structural_model
    L = rp.units.length
    return [f"grid {g} at ({', '.join(f'{v:.4g}' for v in model.xyz[model.grid_index[g]])}) {L}"
            for g in rp.system.grids]  # fmt: skip


def largest_grid(rp) -> int:
    """The grid whose |a| is the ride's largest (over every step)."""
    return int(np.linalg.norm(rp.grid_accelerations, axis=2).max(axis=0).argmax())


def draw_node(panel, rp, i: int, cursor: float) -> None:
    h, g = rp.history, rp.gravity
    a = rp.grid_accelerations[:, i, :] / g
    size = np.linalg.norm(a, axis=1)
    k = int(np.argmax(size))
    data = [h.t, a[:, 0], a[:, 1], a[:, 2], size]
    series = [charts.x_series("t [s]"), charts.line("a_x (elastic only) [g]", "#8c564b", width=1.0),
              charts.line("a_y [g]", "#1f77b4"), charts.line("a_z [g]", "#2ca02c"),
              charts.marked(charts.line(f"|a| [g] (largest {size[k]:.4g} g at {h.t[k]:.4f} s)", "#d62728"),
                            [k])]  # fmt: skip
    panel._set(panel.node_chart, data, series,
               f"Grid {rp.system.grids[i]} acceleration [g], a = T η̈ (the downtrack acceleration of the sled excluded)",
               charts.axes("t [s]", "a [g]"), charts.scales(), cursor=cursor)  # fmt: skip


# ---- table and export


def peaks_markdown(rp) -> str:
    """Per slipper: its vertical, lateral and resultant peaks with their times, impacts, contact time;
    then the cg's largest motions and the largest grid acceleration."""
    u = rp.units
    ens = rp.result.ensemble
    names = [s.name for s in rp.system.slippers]
    lines = [
        f"Peak slipper forces [{u.force}] and when [s]; impacts and time in contact of the vertical/lateral contacts.",
        "",
        "| slipper | vertical | t | lateral | t | resultant | t | impacts | in contact |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name in charts.slipper_order(names):
        cells = []
        for kind in KINDS:
            f, t = peak(rp, kind, name)
            cells += [f"{f:,.0f}", f"{t:.4f}" if f > 0 else "—"]
        by = {d: [c for c, k in enumerate(rp.system.contacts) if k.slipper == name and k.direction == d]
              for d in ("vertical", "lateral")}  # fmt: skip
        impacts = "/".join(str(int(sum(ens.impacts[0, c] for c in by[d]))) if by[d] else "—" for d in by)
        fraction = "/".join(f"{max(ens.contact_fraction[0, c] for c in by[d]):.0%}" if by[d] else "—" for d in by)
        lines.append(f"| {name} | {' | '.join(cells)} | {impacts} | {fraction} |")
    ext = rigid_extremes(rp.system, rp.history)
    L = u.length
    words = []
    for key, label in (("y", "sway"), ("z", "heave"), ("roll", "roll"), ("pitch", "pitch"), ("yaw", "yaw")):
        e = ext[key]
        value = f"{e['max_abs']:.3g} {L}" if key in "yz" else f"{ROTATION_SCALE * e['max_abs']:.3g} mrad"
        words.append(f"{label} {value} (t = {e['time']:.4f} s)")
    i = largest_grid(rp)
    a = np.linalg.norm(rp.grid_accelerations[:, i, :], axis=1) / rp.gravity
    k = int(np.argmax(a))
    lines += [
        "",
        f"Largest cg motion: {', '.join(words)}.",
        "",
        f"Largest grid acceleration: **{a[k]:.4g} g** at grid {rp.system.grids[i]}, t = {rp.history.t[k]:.4f} s.",
    ]
    return "\n".join(lines)


def export_table(rp) -> tuple[list[str], np.ndarray]:
    """The 3-D history CSV (``solver.ride.spatial.results``' columns) and every grid's |a| in g."""
    header = history_columns(rp.system) + [f"|a|_grid{g} [g]" for g in rp.system.grids]
    body = np.column_stack([history_table(rp.system, rp.history),
                            np.linalg.norm(rp.grid_accelerations, axis=2) / rp.gravity])  # fmt: skip
    return header, body  # at full rate: the panel decimates it as the spec asks

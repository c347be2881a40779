"""New-study panel: a form that builds a study spec, submits it, and follows its job.

The form covers what the thesis varied and what an engineer varies next: the model (or an
uploaded deck), its slipper grids, the swept parameters — slipper stiffness, gap and speed, each
a comma-separated list (one value: not swept) — the rail profile kind (or both of the thesis's
kinds, which makes the profile an axis), the run duration, the realizations per case and the
seed, and the ride's damping (the slippers' — Appendix A's ratios or coefficients — and the modes'),
gravity and integrator (``sledyne schema ride``); and the formulation: the 3-D ride (``complete``,
the default for an FE model) with its side faces, pads and rails (``web.panels.submit_spatial``), or
the thesis's planar ride, built as it always was. The spec it builds is an ordinary ``StudySpec``
document (``sledyne schema study``), previewed as YAML under the form and downloadable; the spec
of a study already run can be cloned into the form. Before submitting, the slipper grids are
checked against the picked model (a grid it lacks is named, nothing is submitted); the backend
validates the rest, and its refusal is shown word for word. A progress bar follows the job
until it succeeds (the Study and Ride tabs then offer the new study) or fails (with the reason).
"""

from __future__ import annotations

import html
import json
import threading
import time
from pathlib import PurePath

import yaml

from solver.rail.table1 import THESIS_VMAX_INCHES, THESIS_VMAX_SOURCE
from web.backend.base import BackendError, JobState
from web.form_text import number_list
from web.panels import submit_spatial as spatial
from web.panels.base import Panel
from web.panels.pickers import model_picker
from web.session import Session
from web.slipper_grids import format_slippers, parse_slippers

POLL_SECONDS = 0.5
VMAX_NOTE = "V_max: the thesis does not give it; the thesis examples infer it from its tables (in inches)"
VMAX_SOURCE_NOTE = "where V_max comes from (vmax_source): carried into every ride's notes; empty: not stated"
PROFILES = {
    "SLEDYNE segments (thesis §IV)": [{"kind": "sledyne"}],
    "Monte Carlo, per slipper (thesis Table 1)": [{"kind": "montecarlo", "correlation": "slipper"}],
    "Monte Carlo, per rail": [{"kind": "montecarlo", "correlation": "rail"}],
    "both SLEDYNE and Monte Carlo (the thesis study)": [
        {"kind": "sledyne"},
        {"kind": "montecarlo", "correlation": "slipper"},
    ],
    "PSD synthesis, FRA class 4": [{"kind": "psd", "fra_class": 4}],
    "PSD synthesis, FRA class 6": [{"kind": "psd", "fra_class": 6}],
}
# (form field, axis name, dotted path into the ride spec)
SWEEPS = (("stiffness", "k", "slippers.stiffness"), ("gap", "gap", "slippers.gap"), ("speed", "v", "velocity"))
DAMPING = {
    "Appendix A: damping ratios ξ_z, ξ_θ": "appendix_a",
    "coefficients c_F, c_A per slipper": "coefficients",
}
INTEGRATORS = {
    "SLEDYNE fixed step (thesis)": "sledyne",
    "converged: refine until the peaks stop moving": "converged",
}
NO_CLONE = "(pick a study)"


def check_slipper_grids(grids: dict[str, int], model, title: str) -> None:
    """ValueError naming each slipper whose grid ``model`` (a StructuralModel) does not have."""
    known = model.grid_index
    missing = [(name, grid) for name, grid in grids.items() if grid not in known]
    if not missing:
        return
    ids = sorted(known)
    span = f" (its {len(ids)} grids run {ids[0]}–{ids[-1]})" if ids else ""
    which = "; ".join(f"slipper {name}: grid {grid}" for name, grid in missing)
    raise ValueError(f"{which} not in the model {title}{span}. Nothing was submitted.")


def spec_yaml(spec: dict) -> str:
    return yaml.safe_dump(json.loads(json.dumps(spec)), sort_keys=False, allow_unicode=True)


def build_spec(
    *,
    name: str,
    slipper_grids: dict[str, int],
    stiffness: list[float],
    gap: list[float],
    speed: list[float],
    duration: float,
    profile: str,
    vmax: float,
    realizations: int,
    seed: int | None,
    modes: int,
    damping: dict | None = None,
    modal_damping: float = 0.02,
    gravity: bool = True,
    integrator: dict | None = None,
    spatial_choice: spatial.SpatialChoice | None = None,
    vmax_source: str = "",
) -> dict:
    """The StudySpec document of the form (the model is filled in by the backend). ``damping``: the
    slippers' (``{"kind": "appendix_a", "bounce_ratio", "pitch_ratio"}`` or ``{"kind":
    "coefficients", "forward", "aft"}``; None: Appendix A's 0.03, 0.03); ``integrator``: the ride
    spec's (``{"method": "sledyne", "steps_per_station": 10}``, or ``converged`` with its tolerance);
    ``spatial_choice``: the 3-D fields, which make it a complete-formulation study (None: thesis);
    ``vmax_source``: where V_max comes from, in the histogram profiles (empty: left out)."""
    source = {"vmax_source": vmax_source.strip()} if vmax_source.strip() else {}
    profiles = [dict(p, vmax=vmax, **source) if p["kind"] != "psd" else dict(p) for p in PROFILES[profile]]
    if spatial_choice is not None:
        profiles = [spatial.with_rails(p, spatial_choice) for p in profiles]
    base = {
        "formulation": "thesis",  # the planar ride's fields (vertical slippers, four of them)
        "modes": modes,
        "modal_damping": modal_damping,
        "slippers": {
            "grids": slipper_grids, "stiffness": stiffness[0], "gap": gap[0],
            "damping": damping or {"kind": "appendix_a", "bounce_ratio": 0.03, "pitch_ratio": 0.03},
        },
        "velocity": speed[0],
        "duration": duration,
        "gravity": bool(gravity),
        "profile": profiles[0],
        "integrator": integrator or {"method": "sledyne", "steps_per_station": 10.0},
    }  # fmt: skip
    grid = [
        {"name": axis, "path": path, "values": values}
        for (field, axis, path), values in zip(SWEEPS, (stiffness, gap, speed), strict=True)
        if len(values) > 1
    ]
    if spatial_choice is not None:
        base["formulation"] = "complete"
        base["slippers"].update(spatial.slippers_part(spatial_choice))
        grid += spatial.lateral_axes(spatial_choice)
    if len(profiles) > 1:
        grid.append({"name": "profile", "path": "profile", "values": profiles})
    spec = {
        "name": name or "viewer study",
        "description": "submitted from the sledyne viewer",
        "base": base,
        "grid": grid,
        "realizations": realizations,
        "tables": "thesis" if realizations == 1 and len(profiles) > 1 else "generic",
    }
    if seed:
        spec["seed"] = seed
    return spec


def form_values(spec: dict) -> tuple[dict, list[str]]:
    """A study spec document as the form's field values, and what of it the form cannot hold (said,
    not silently dropped): the inverse of ``build_spec`` for what the form offers."""
    base = dict(spec.get("base") or {})
    slippers = dict(base.get("slippers") or {})
    three_d, left = spatial.spatial_values(spec)
    out: dict = {"formulation": three_d.pop("formulation"), "name": f"{spec.get('name', 'study')} (clone)"}
    if slippers.get("grids"):
        out["slippers"] = format_slippers(slippers["grids"])
    swept = {a.get("name") or a.get("path"): a for a in spec.get("grid") or []}
    by_path = {a.get("path"): a for a in spec.get("grid") or [] if isinstance(a.get("path"), str)}
    scalar = {"stiffness": slippers.get("stiffness"), "gap": slippers.get("gap"), "speed": base.get("velocity")}
    for field, _axis, path in SWEEPS:
        axis = by_path.get(path)
        values = axis["values"] if axis else [scalar[field]] if scalar[field] is not None else None
        if isinstance(values, list) and all(isinstance(v, int | float) for v in values):
            out[field] = ", ".join(f"{float(v):g}" for v in values)
        elif values is not None:
            left.append(f"{field} {values!r} (not a number or a list of numbers)")
    profiles = list(by_path["profile"]["values"]) if "profile" in by_path else [base.get("profile") or {}]
    choice = _profile_choice(profiles)
    if choice is None:
        left.append(f"the rail profile {json.dumps(profiles)} (the form's profiles are its list's)")
    else:
        out["profile"] = choice
        vmax = next((p.get("vmax") for p in profiles if "vmax" in p), None)
        if vmax is not None:
            out["vmax"] = float(vmax)
            out["vmax_source"] = next((p["vmax_source"] for p in profiles if p.get("vmax_source")), "")
    known = {p for _, _, p in SWEEPS} | {p for _, _, p in spatial.LATERAL_SWEEPS} | {"profile"}
    others = [n for n, a in swept.items() if a.get("path") not in known]
    left += [f"swept parameter {n}" for n in others]
    if spec.get("zip"):
        left.append("zipped axes")
    if isinstance(base.get("velocity"), dict):
        left.append("a velocity table")
    for key in ("aero", "modal_model", "reduced_model"):
        if base.get(key):
            left.append(key)
    out["duration"] = float(base.get("duration", 2.001))
    out["realizations"] = int(spec.get("realizations", 1))
    out["seed"] = int(spec.get("seed") or 0)
    if isinstance(base.get("modes"), int):
        out["modes"] = base["modes"]
    elif base.get("modes") is not None:
        left.append(f"modes {base['modes']} (the form takes the first n)")
    damping = dict(slippers.get("damping") or {"kind": "appendix_a"})
    kind = damping.get("kind", "appendix_a")
    out["damping"] = next(label for label, k in DAMPING.items() if k == kind)
    if kind == "appendix_a":
        out["bounce_ratio"] = float(damping.get("bounce_ratio", 0.03))
        out["pitch_ratio"] = float(damping.get("pitch_ratio", 0.03))
    else:
        out["forward"] = float(damping.get("forward", 0.0))
        out["aft"] = float(damping.get("aft", 0.0))
    modal = base.get("modal_damping", 0.02)
    if isinstance(modal, int | float):
        out["modal_damping"] = float(modal)
    else:
        left.append("modal damping per mode")
    out["gravity"] = bool(base.get("gravity", True))
    integrator = dict(base.get("integrator") or {"method": "sledyne"})
    method = integrator.get("method", "sledyne")
    out["integrator"] = next(label for label, m in INTEGRATORS.items() if m == method)
    out["steps_per_station"] = float(integrator.get("steps_per_station", 10.0))
    out["tolerance"] = float(integrator.get("tolerance", 0.005))
    if slippers.get("overrides"):
        left.append("slippers.overrides")
    return out | three_d, left


def _profile_choice(profiles: list[dict]) -> str | None:
    def bare(p):  # the rails and alignment are the 3-D fields'
        return {k: v for k, v in p.items() if k not in ("vmax", "vmax_source", "seed", "rails", "alignment")}

    wanted = [bare(p) for p in profiles]
    return next((label for label, ps in PROFILES.items() if [bare(p) for p in ps] == wanted), None)


class SubmitPanel(Panel):
    def __init__(self, session: Session):
        super().__init__(session)
        gui = self.gui
        self.models = model_picker(self, on_refill=lambda changed: self._pick_model(), on_empty=self._no_models)
        self.upload = gui.add_upload_button("Upload a deck (.bdf, .dat, .yaml, .json)", icon="upload")
        with gui.add_folder("Clone an existing study's spec", expand_by_default=False):
            self.clone_from = gui.add_dropdown("Study to clone", (NO_CLONE,))
            self.clone = gui.add_button("Load its spec into the form", icon="copy")
            self.clone_note = gui.add_markdown("")
        self.name = gui.add_text("Study name", "viewer study")
        self.slippers = gui.add_text("Slipper grids", "", hint="name=grid pairs, e.g. F1=61 F2=63 A1=11 A2=13")
        self.formulation = gui.add_dropdown(
            "Formulation",
            tuple(spatial.FORMULATIONS),
            hint="formulation (ride spec): complete is the FE model's default",
        )
        with gui.add_folder("Swept parameters (comma-separated; one value = not swept)"):
            self.stiffness = gui.add_text("Slipper stiffness k", "480000, 960000, 1920000")
            self.gap = gui.add_text("Slipper gap ε", "0.125")
            self.speed = gui.add_text("Speed v", "24000")
        self.profile = gui.add_dropdown(
            "Rail profile", tuple(PROFILES), initial_value="Monte Carlo, per slipper (thesis Table 1)"
        )
        self.vmax = gui.add_number("V_max", THESIS_VMAX_INCHES, min=1e-6, step=0.001, hint=VMAX_NOTE)
        self.vmax_source = gui.add_text("V_max source", THESIS_VMAX_SOURCE, hint=VMAX_SOURCE_NOTE)
        self.spatial = spatial.SpatialFields(gui)
        self.duration = gui.add_number("Duration t_f [s]", 2.001, min=0.001, step=0.1)
        self.realizations = gui.add_number("Realizations per case", 1, min=1, max=100000, step=1)
        self.seed = gui.add_number("Seed (0: draw one)", 0, min=0, step=1)
        self.modes = gui.add_number("Modes", 6, min=1, max=30, step=1)
        with gui.add_folder("Damping, gravity and integrator"):
            self.damping = gui.add_dropdown("Slipper damping", tuple(DAMPING), hint="slippers.damping (ride spec)")
            self.bounce_ratio = gui.add_number("Bounce ratio ξ_z", 0.03, min=0.0, max=0.99, step=0.005)
            self.pitch_ratio = gui.add_number("Pitch ratio ξ_θ", 0.03, min=0.0, max=0.99, step=0.005)
            self.forward = gui.add_number("Forward c_F", 0.0, min=0.0, step=1.0, visible=False)
            self.aft = gui.add_number("Aft c_A", 0.0, min=0.0, step=1.0, visible=False)
            self.modal_damping = gui.add_number(
                "Modal damping ξ_j", 0.02, min=0.0, max=0.99, step=0.005, hint="of every elastic mode (eq. 39)"
            )
            self.gravity = gui.add_checkbox("Gravity", True, hint="the weight W = m g (eq. 40)")
            self.integrator = gui.add_dropdown("Integrator", tuple(INTEGRATORS))
            self.steps = gui.add_number("Steps per station", 10.0, min=0.1, step=1.0, hint="h = Δ / (n v)")
            self.tolerance = gui.add_number(
                "Tolerance", 0.005, min=1e-6, max=0.99, step=0.001, visible=False,
                hint="the peak-force change that stops refinement",
            )  # fmt: skip
        self.submit = gui.add_button("Submit study", icon="player-play", color="green")
        self.progress = gui.add_progress_bar(0.0, visible=False)
        self.status = gui.add_markdown("")
        with gui.add_folder("Spec preview (YAML)", expand_by_default=False):
            self.preview = gui.add_html("")
            self.download = gui.add_button("Download the spec (YAML)", icon="download")
        self._job: JobState | None = None
        self._stop = threading.Event()
        session.on_close(self._stop.set)
        self.choices.on_change(self.models.dropdown, lambda user: self._pick_model())
        self.upload.on_upload(lambda _: self._upload())
        self.submit.on_click(lambda _: self._submit())
        self.download.on_click(lambda _: self._download())
        self.clone.on_click(lambda _: self._clone())
        for control in (self.damping, self.integrator, self.formulation, self.profile, *self.spatial.switches()):
            control.on_update(lambda _: self._show_fields())
        for control in self._fields():
            control.on_update(lambda _: self._preview())
        session.subscribe("studies-changed", lambda _key: self._list_studies())

    def _fields(self) -> list:
        return [
            self.name, self.slippers, self.stiffness, self.gap, self.speed, self.profile, self.vmax,
            self.vmax_source, self.duration, self.realizations, self.seed, self.modes, self.damping,
            self.bounce_ratio, self.pitch_ratio, self.forward, self.aft, self.modal_damping, self.gravity,
            self.integrator,
            self.steps, self.tolerance, self.formulation, *self.spatial.controls(),
        ]  # fmt: skip

    def start(self) -> None:
        self.models.refresh()
        self._list_studies()
        self._show_fields()

    def _show_fields(self) -> None:
        ratios = DAMPING[self.damping.value] == "appendix_a"
        for control in (self.bounce_ratio, self.pitch_ratio):
            control.visible = ratios
        for control in (self.forward, self.aft):
            control.visible = not ratios
        self.spatial.show(self.complete, psd=self._profile_is_psd())
        self.tolerance.visible = INTEGRATORS[self.integrator.value] == "converged"
        self._preview()

    @property
    def complete(self) -> bool:
        """The form builds a 3-D (complete-formulation) study."""
        return spatial.FORMULATIONS[self.formulation.value] == "complete"

    def _profile_is_psd(self) -> bool:
        return all(p["kind"] == "psd" for p in PROFILES[self.profile.value])

    def _preview(self) -> None:
        """The spec the form would submit, as YAML (or why there is none yet)."""
        try:
            text = spec_yaml(self.form_spec())
        except ValueError as exc:
            text = f"# not a spec yet: {exc}"
        self.preview.content = (
            '<pre style="font-size:10px;line-height:1.3;max-height:360px;overflow:auto;margin:0">'
            + html.escape(text)
            + "</pre>"
        )

    def _download(self) -> None:
        try:
            spec = self.form_spec()
        except ValueError as exc:
            self.status.content = f"⚠ {html.escape(str(exc), quote=False)}"
            return
        entry = self.models.selected()
        if entry is not None:  # what `sledyne study` needs beside it: the model, by the name the viewer knows
            spec["base"] = {"model": entry.title.split(" (")[0], **spec["base"]}
        stem = "".join(c if c.isalnum() or c in "-_" else "-" for c in spec["name"]).strip("-") or "study"
        self.session.download(f"{stem}.yaml", spec_yaml(spec).encode())

    def _list_studies(self) -> None:
        try:
            studies = self.session.backend.list_studies()
        except BackendError:
            return
        self._studies = {s.label: s for s in studies}
        self.choices.refill(self.clone_from, list(self._studies) or [NO_CLONE])

    def _clone(self) -> None:
        entry = getattr(self, "_studies", {}).get(self.clone_from.value)
        if entry is None:
            self.clone_note.content = "Pick a study to clone."
            return
        try:
            spec = self.session.backend.study_data(entry.id).spec
        except BackendError as exc:
            self.clone_note.content = f"⚠ {html.escape(str(exc), quote=False)}"
            return
        values, left = form_values(spec)
        model = (spec.get("base") or {}).get("model")
        picked = self._pick_model_named(model) if model else None
        if picked is not None:
            self._pick_model()  # its units in the labels (and its grids, which the spec's then replace)
        self.fill(values)
        notes = [f"Loaded the spec of study **{entry.id}** ({html.escape(entry.title)})."]
        if model and picked is None:
            notes.append(f"Its model {html.escape(PurePath(str(model)).name)} is not in the list: pick one.")
        elif picked is not None:
            notes.append(f"Model: {html.escape(picked)}.")
        if left:
            notes.append("Not carried over (the form does not offer it): " + html.escape("; ".join(left)) + ".")
        self.clone_note.content = " ".join(notes)

    def _pick_model_named(self, model: str) -> str | None:
        """Pick the model entry whose file is the spec's model (by file name); its label, or None."""
        name = PurePath(str(model)).name
        entry = next((e for e in self.models.entries if e.key.endswith(":" + name) or e.title.startswith(name)), None)
        if entry is None:
            return None
        self.models.dropdown.value = entry.title
        return entry.title

    def fill(self, values: dict) -> None:
        """Set the form's fields from ``form_values``."""
        grids = values.pop("slippers", None)
        for key, value in values.items():
            control = {"steps_per_station": self.steps}.get(key) or getattr(self, key, None)
            (control or getattr(self.spatial, key)).value = value
        if grids is not None:
            self.slippers.value = grids  # after the model: picking one fills in its own grids
        self._show_fields()

    def _no_models(self) -> None:
        self.models.dropdown.options = ["(upload a deck)"]

    def _pick_model(self) -> None:
        entry = self.models.selected()
        if entry is None:
            return
        self.slippers.value = format_slippers(entry.slipper_grids)
        units = entry.units
        if units is None:
            try:
                units = self.session.backend.load_model(entry.key).units
            except BackendError:
                units = None
        if units:
            from solver.units import unit_system

            u = unit_system(units)
            self.stiffness.label = f"Slipper stiffness k [{u.force}/{u.length}]"
            self.gap.label = f"Slipper gap ε [{u.length}]"
            self.speed.label = f"Speed v [{u.length}/s]"
            self.vmax.label = f"V_max [{u.length}]"
            self.forward.label = f"Forward c_F [{u.force}·s/{u.length}]"
            self.aft.label = f"Aft c_A [{u.force}·s/{u.length}]"
            self.spatial.set_units(u)

    def _upload(self) -> None:
        file = self.upload.value
        try:
            entry = self.session.backend.add_model(file.name, file.content)
        except BackendError as exc:
            self.status.content = f"⚠ {html.escape(str(exc), quote=False)}"
            return
        self.status.content = f"Uploaded **{html.escape(file.name)}**."
        self.session.publish("models-changed", entry.key)

    def form_spec(self) -> dict:
        grids = parse_slippers(self.slippers.value)
        if not grids:
            raise ValueError("slipper grids: give the grid of each slipper, e.g. F1=61 F2=63 A1=11 A2=13")
        if DAMPING[self.damping.value] == "appendix_a":
            damping = {
                "kind": "appendix_a",
                "bounce_ratio": float(self.bounce_ratio.value),
                "pitch_ratio": float(self.pitch_ratio.value),
            }
        else:
            damping = {"kind": "coefficients", "forward": float(self.forward.value), "aft": float(self.aft.value)}
        integrator = {"method": INTEGRATORS[self.integrator.value], "steps_per_station": float(self.steps.value)}
        if integrator["method"] == "converged":
            integrator["tolerance"] = float(self.tolerance.value)
        return build_spec(
            name=self.name.value.strip(),
            slipper_grids=grids,
            stiffness=number_list(self.stiffness.value, "slipper stiffness"),
            gap=number_list(self.gap.value, "slipper gap"),
            speed=number_list(self.speed.value, "speed"),
            duration=float(self.duration.value),
            profile=self.profile.value,
            vmax=float(self.vmax.value),
            vmax_source=str(self.vmax_source.value),
            realizations=int(self.realizations.value),
            seed=int(self.seed.value) or None,
            modes=int(self.modes.value),
            damping=damping,
            modal_damping=float(self.modal_damping.value),
            gravity=bool(self.gravity.value),
            integrator=integrator,
            spatial_choice=self.spatial.choice(self._profile_is_psd()) if self.complete else None,
        )

    def _submit(self) -> None:
        entry = self.models.selected()
        if entry is None:
            self.status.content = "⚠ pick or upload a model first"
            return
        try:
            spec = self.form_spec()
            check_slipper_grids(
                spec["base"]["slippers"]["grids"], self.session.backend.load_model(entry.key), entry.title
            )
            job = self.session.backend.submit_study(spec, entry.key)
        except (ValueError, BackendError) as exc:
            self.status.content = f"⚠ {html.escape(str(exc), quote=False)}"
            return
        self._job = job
        self.submit.disabled = True
        self._show(job)
        threading.Thread(target=self._follow, args=(job.id,), name="job-follower", daemon=True).start()

    def _follow(self, job_id: str) -> None:
        while not self._stop.is_set():
            try:
                job = self.session.backend.job(job_id)
            except BackendError as exc:
                self.status.content = f"⚠ {html.escape(str(exc), quote=False)}"
                break
            self._show(job)
            if job.finished:
                if job.study_id is not None:
                    self.session.publish("studies-changed", job.study_id)
                break
            time.sleep(POLL_SECONDS)
        self.submit.disabled = False

    def _show(self, job: JobState) -> None:
        self.progress.visible = True
        self.progress.value = min(max(job.percent, 0.0), 100.0)
        self.progress.animated = not job.finished
        self.progress.color = {"succeeded": "green", "failed": "red", "canceled": "gray"}.get(job.status, "blue")
        study = f" (study {job.study_id})" if job.study_id is not None else ""
        text = f"Job **{html.escape(job.id)}**{study}: **{job.status}**, {job.done} of {job.total} rides done."
        if job.status == "succeeded":
            text += " Its results are in the **Study** and **Ride** tabs."
        if job.error:
            text += f"\n\n⚠ {html.escape(job.error, quote=False)}"
        self.status.content = text

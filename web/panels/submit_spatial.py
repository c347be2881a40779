"""The New-study form's 3-D fields (``formulation: complete``): side faces, pads, rails, alignment.

The complete formulation (docs/ride-3d.md) takes, beyond the planar form's fields, the slippers'
lateral law ``slippers.lateral`` — side stiffness k_y, total side clearance ε_y, side damping c_y
(blank: each slipper's vertical dashpot c_s, which the run notes as ASSUMED) —, the pad width
``slippers.pad_width`` (b_s > 0: the pad resists roll), the rails (the profile's ``rails``: dual
or monorail; on two rails, optionally the rail each slipper rides, ``slippers.rails``) and, for a
PSD profile, the rails' alignment tracks (``profile.alignment``). k_y and ε_y are lists like the
planar sweeps: more than one value makes them axes of the study. The thesis formulation is
planar and refuses every one of these fields, so a thesis study carries none: the fields show
only while the complete formulation is picked.
"""

from __future__ import annotations

from dataclasses import dataclass

from web.form_text import format_pairs, name_pairs, number_list, optional_number

FORMULATIONS = {
    "complete: 3-D (sway, roll, yaw; side faces)": "complete",
    "thesis: planar 1980 ride (bounce, pitch)": "thesis",
}
RAIL_LAYOUTS = {"two rails (right, left)": "dual", "monorail (one railhead)": "monorail"}
ALIGNMENTS = {"none: rails straight sideways": None, "FRA class 4": 4, "FRA class 6": 6}
# (form field, axis name, dotted path into the ride spec): lists of more than one value are swept
LATERAL_SWEEPS = (
    ("lateral_stiffness", "k_y", "slippers.lateral.stiffness"),
    ("lateral_gap", "gap_y", "slippers.lateral.gap"),
)
ASSUMED_DAMPING = (
    "Side damping c_y left blank: each slipper's side faces take its vertical dashpot c_s. "
    "That is an assumption (ASSUMED), and the run's notes say so."
)
RAILS_HINT = "name=rail pairs (right, left), e.g. F1=right F2=left; blank: F1, A1 right, F2, A2 left, else by y"


@dataclass(frozen=True)
class SpatialChoice:
    """What the 3-D fields say. ``lateral_stiffness`` None: no side faces (vertical slippers only)."""

    lateral_stiffness: list[float] | None
    lateral_gap: list[float]
    lateral_damping: float | None = None  # None: the vertical c_s (ASSUMED)
    pad_width: float = 0.0
    rails: str = "dual"
    slipper_rails: dict[str, str] | None = None
    alignment: int | None = None  # the FRA class of the alignment PSD; None: straight sideways
    alignment_coherence: float = 0.0


def slippers_part(choice: SpatialChoice) -> dict:
    """The ``slippers`` entries of the complete formulation (first values of the swept lists)."""
    out: dict = {}
    if choice.lateral_stiffness is not None:
        lateral = {"stiffness": choice.lateral_stiffness[0], "gap": choice.lateral_gap[0]}
        if choice.lateral_damping is not None:
            lateral["damping"] = choice.lateral_damping
        out["lateral"] = lateral
    if choice.pad_width:
        out["pad_width"] = choice.pad_width
    if choice.slipper_rails and choice.rails == "dual":
        out["rails"] = dict(choice.slipper_rails)
    return out


def with_rails(profile: dict, choice: SpatialChoice) -> dict:
    """``profile`` on the chosen rails, with its alignment tracks when it is a PSD profile."""
    out = dict(profile)
    if choice.rails == "monorail":
        out["rails"] = "monorail"
        if out.get("kind") == "montecarlo":
            out["correlation"] = "rail"  # a monorail has one track: no independent per-slipper profiles
    if choice.alignment is not None and out.get("kind") == "psd":
        coherence = 0.0 if choice.rails == "monorail" else choice.alignment_coherence
        out["alignment"] = {"fra_class": choice.alignment, "coherence": coherence}
    return out


def lateral_axes(choice: SpatialChoice) -> list[dict]:
    """The study's axes over k_y and ε_y, where more than one value was given."""
    if choice.lateral_stiffness is None:
        return []
    values = {"lateral_stiffness": choice.lateral_stiffness, "lateral_gap": choice.lateral_gap}
    return [
        {"name": axis, "path": path, "values": values[field]}
        for field, axis, path in LATERAL_SWEEPS
        if len(values[field]) > 1
    ]


def spatial_values(spec: dict) -> tuple[dict, list[str]]:
    """A study spec's formulation and 3-D fields as the form's values, and what the form cannot
    hold of them (said, not dropped)."""
    base = dict(spec.get("base") or {})
    slippers = dict(base.get("slippers") or {})
    formulation = base.get("formulation") or ("thesis" if base.get("modal_model") else "complete")
    out: dict = {"formulation": next(label for label, f in FORMULATIONS.items() if f == formulation)}
    by_path = {a.get("path"): a for a in spec.get("grid") or [] if isinstance(a.get("path"), str)}
    profiles = list(by_path["profile"]["values"]) if "profile" in by_path else [base.get("profile") or {}]
    layouts = {(p.get("rails", "dual"), _alignment_key(p)) for p in profiles}
    if formulation == "thesis":  # the 3-D fields keep what they hold: a thesis study has none of them
        planar = layouts == {("dual", None)}
        return out, [] if planar else ["profile.rails and profile.alignment (the form offers them in 3-D)"]
    left: list[str] = []
    lateral = slippers.get("lateral")
    out["side_faces"] = bool(lateral)
    for field, _axis, path in LATERAL_SWEEPS:
        axis = by_path.get(path)
        key = path.rsplit(".", 1)[1]
        values = axis["values"] if axis else [lateral[key]] if lateral and key in lateral else None
        if values is not None:
            out[field] = ", ".join(f"{float(v):g}" for v in values)
    if lateral and lateral.get("damping") is not None:
        out["lateral_damping"] = f"{float(lateral['damping']):g}"
    elif lateral:
        out["lateral_damping"] = ""
    out["pad_width"] = float(slippers.get("pad_width") or 0.0)
    out["slipper_rails"] = format_pairs(slippers["rails"]) if slippers.get("rails") else ""
    if len(layouts) > 1:
        left.append("rails or alignment that differ between the swept profiles")
    (rails, alignment), *_ = sorted(layouts, key=repr)
    out["rails"] = next((label for label, r in RAIL_LAYOUTS.items() if r == rails), next(iter(RAIL_LAYOUTS)))
    if alignment is not None:
        fra_class, coherence = alignment
        label = next((label for label, c in ALIGNMENTS.items() if c == fra_class), None)
        if label is None:
            left.append(f"profile.alignment {fra_class} (the form offers FRA classes 4 and 6)")
        else:
            out["alignment"] = label
            out["alignment_coherence"] = float(coherence)
    else:
        out["alignment"] = next(iter(ALIGNMENTS))
    return out, left


def _alignment_key(profile: dict):
    """(FRA class, coherence) of a profile's alignment; None without one; the whole document when
    it is not an FRA class (a table, wavelength limits), which the form cannot hold."""
    alignment = profile.get("alignment")
    if not alignment:
        return None
    extra = set(alignment) - {"fra_class", "coherence"}
    if extra or "fra_class" not in alignment:
        return (repr(alignment), 0.0)
    return (alignment["fra_class"], float(alignment.get("coherence", 0.0)))


class SpatialFields:
    """The 3-D fields in their folder, shown while the form's formulation is complete."""

    def __init__(self, gui):
        self.folder = gui.add_folder("3-D ride: side faces, pads and rails")
        with self.folder:
            self.side_faces = gui.add_checkbox(
                "Side faces", True, hint="slippers.lateral: each slipper grips its railhead sideways too"
            )
            self.lateral_stiffness = gui.add_text(
                "Side stiffness k_y", "960000", hint="of each slipper's side faces; comma-separated: swept"
            )
            self.lateral_gap = gui.add_text(
                "Side clearance ε_y", "0.125", hint="total: ε_y/2 each side of the railhead; comma-separated: swept"
            )
            self.lateral_damping = gui.add_text(
                "Side damping c_y", "", hint="in contact only; blank: the slipper's vertical dashpot c_s (ASSUMED)"
            )
            self.damping_note = gui.add_markdown("")
            self.pad_width = gui.add_number(
                "Pad width b_s", 0.0, min=0.0, step=0.5, hint="across the railhead; > 0: the pad resists roll, k b_s²/4"
            )
            self.rails = gui.add_dropdown("Rails", tuple(RAIL_LAYOUTS), hint="profile.rails")
            self.slipper_rails = gui.add_text("Slipper rails", "", hint=RAILS_HINT)
            self.alignment = gui.add_dropdown(
                "Rail alignment", tuple(ALIGNMENTS), hint="profile.alignment: the rails' lateral irregularity (PSD)"
            )
            self.alignment_coherence = gui.add_number(
                "Alignment coherence", 0.5, min=0.0, max=1.0, step=0.05,
                hint="of the two rails' alignments (0 independent, 1 identical)",
            )  # fmt: skip
            self.alignment_note = gui.add_markdown("")

    def controls(self) -> list:
        return [
            self.side_faces, self.lateral_stiffness, self.lateral_gap, self.lateral_damping, self.pad_width,
            self.rails, self.slipper_rails, self.alignment, self.alignment_coherence,
        ]  # fmt: skip

    def switches(self) -> list:
        """The fields that show or hide others (or a note)."""
        return [self.side_faces, self.lateral_damping, self.rails, self.alignment]

    def show(self, complete: bool, psd: bool) -> None:
        """Only the fields that apply: none for the thesis formulation, the alignment for a PSD profile."""
        self.folder.visible = complete
        faces = bool(self.side_faces.value)
        for control in (self.lateral_stiffness, self.lateral_gap, self.lateral_damping):
            control.visible = faces
        blank = not str(self.lateral_damping.value).strip()
        self.damping_note.content = ASSUMED_DAMPING if faces and blank else ""
        dual = RAIL_LAYOUTS[self.rails.value] == "dual"
        self.slipper_rails.visible = dual
        self.alignment.disabled = not psd
        self.alignment_coherence.visible = psd and dual and ALIGNMENTS[self.alignment.value] is not None
        self.alignment_note.content = (
            "" if psd else "Rail alignment: PSD profiles only; these rails are straight sideways."
        )

    def set_units(self, u) -> None:
        """Labels in the model's unit system ``u`` (``solver.units.unit_system``)."""
        self.lateral_stiffness.label = f"Side stiffness k_y [{u.force}/{u.length}]"
        self.lateral_gap.label = f"Side clearance ε_y [{u.length}]"
        self.lateral_damping.label = f"Side damping c_y [{u.force}·s/{u.length}]"
        self.pad_width.label = f"Pad width b_s [{u.length}]"

    def choice(self, profile_is_psd: bool) -> SpatialChoice:
        """The fields' values (a ValueError names the field that cannot be read)."""
        faces = bool(self.side_faces.value)
        alignment = ALIGNMENTS[self.alignment.value] if profile_is_psd else None
        return SpatialChoice(
            lateral_stiffness=number_list(self.lateral_stiffness.value, "side stiffness k_y") if faces else None,
            lateral_gap=number_list(self.lateral_gap.value, "side clearance ε_y") if faces else [],
            lateral_damping=optional_number(self.lateral_damping.value, "side damping c_y") if faces else None,
            pad_width=float(self.pad_width.value),
            rails=RAIL_LAYOUTS[self.rails.value],
            slipper_rails=name_pairs(self.slipper_rails.value, "slipper rails", "F1=right F2=left"),
            alignment=alignment,
            alignment_coherence=float(self.alignment_coherence.value),
        )

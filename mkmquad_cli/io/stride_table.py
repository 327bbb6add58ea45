"""The stride table of `classify -o`: one row per stride, every parameter a column."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..core.gait_types import GaitAnalysis
from ..core.limbs import LIMBS
from .atomic import atomic_write
from .csv_safe import to_csv


def stride_frame(ga: GaitAnalysis, individual: str | None = None) -> pd.DataFrame:
    """One row per stride; with ``individual`` (one animal of a multi-animal file) a first
    column names it, as in the support table."""
    rows = []
    bout_of = {}
    for b_i, b in enumerate(ga.bouts):
        for s_i in range(b.first_stride, b.first_stride + b.strides):
            bout_of[s_i] = b_i
    for i, s in enumerate(ga.strides):
        row = {
            "stride": i, "bout": bout_of.get(i), "start_frame": s.start, "end_frame": s.end,
            "start_s": s.start / ga.fps, "end_s": s.end / ga.fps, "period_s": s.period_s,
            "stride_frequency_hz": 1.0 / s.period_s if s.period_s else None, "gait": s.gait,
            "subtype": s.subtype, "speed_class": s.speed_class, "steady": s.steady,
            "unsteady_reason": s.unsteady_reason, "reason": s.reason, "timing": s.timing,
            "start_time_s": s.start_s, "beta": s.duty_hind,
            "limb_phase": s.limb_phase, "fore_phase": s.fore_phase, "hind_phase": s.hind_phase,
            "fore_lead": s.fore_lead, "hind_lead": s.hind_lead, "beats": s.beats,
            "suspensions": s.suspensions, "suspension_fraction": s.suspension_fraction,
            "frame_pct": s.frame_pct, "speed": s.speed, "stride_length": s.stride_length,
            "froude": s.froude,
        }
        for k in LIMBS:
            row[f"duty_{k}"] = s.duty_factor[k]
            row[f"touchdown_{k}"] = s.touchdown[k]
            row[f"touchdown_s_{k}"] = s.touchdown_s.get(k)
            row[f"lift_off_s_{k}"] = s.lift_off_s.get(k)
        for name, values in (("symmetry", s.symmetry), ("step_length", s.step_length),
                             ("step_width", s.step_width), ("overreach", s.overreach)):
            for key, v in values.items():
                row[f"{name}_{key}"] = v
        rows.append(row)
    frame = pd.DataFrame(rows)
    if individual is not None:
        frame.insert(0, "individual", individual)
    return frame


def with_individual(doc: dict, individual: str | None) -> dict:
    """A classification's JSON (``GaitAnalysis.to_dict``) naming its animal: at the top and in
    every stride row, like the CSV's column (unchanged for a single-animal file)."""
    if individual is None:
        return doc
    return {**doc, "individual": individual,
            "strides": [{"individual": individual, **s} for s in doc.get("strides", [])]}


def stride_units(columns, length_unit: str | None) -> dict[str, str]:
    """The unit of every column of `stride_frame` ("" for counts, names and flags; lengths in
    the data's unit)."""
    lu = length_unit or "units"
    fixed = {"start_s": "s", "end_s": "s", "period_s": "s", "stride_frequency_hz": "Hz",
             "beta": "%", "limb_phase": "%", "fore_phase": "%", "hind_phase": "%",
             "suspension_fraction": "1", "frame_pct": "%", "speed": f"{lu}/s",
             "stride_length": lu, "froude": "1", "start_frame": "frame", "end_frame": "frame"}
    out = {}
    for c in columns:
        if c in fixed:
            out[c] = fixed[c]
        elif c.startswith("duty_"):
            out[c] = "1 (fraction of the stride)"
        elif c.startswith("touchdown_"):
            out[c] = "frame"
        elif c.startswith("symmetry_"):
            out[c] = "% (0 = symmetric)"
        elif c.startswith(("step_length_", "step_width_", "overreach_")):
            out[c] = lu
        else:
            out[c] = ""
    return out


def write_stride_table(ga: GaitAnalysis, path: str | Path, units: str | None = None,
                       individual: str | None = None) -> None:
    """The table; with ``units`` (the data's length unit) also ``<name>.units.json`` beside it,
    the unit of every column; with ``individual``, its first column."""
    frame = stride_frame(ga, individual)
    with atomic_write(path, "w", newline="") as f:
        to_csv(frame, f)
    if units is not None:
        from .jsonutil import dumps

        path = Path(path)
        with atomic_write(path.with_name(path.stem + ".units.json")) as f:
            f.write(dumps({"table": path.name, "units": stride_units(frame.columns, units)})
                    + "\n")

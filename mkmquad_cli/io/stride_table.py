"""The stride table of `classify -o` (and `analyze`'s strides.csv, the rows of `batch`): one row
per stride, every parameter a column, in one fixed order, each column with its unit and its
definition (`COLUMNS`: the list docs/gaits.md defines, checked by a test)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from ..core.gait_types import GaitAnalysis
from ..core.limbs import LIMBS
from .atomic import atomic_write
from .csv_safe import write_rows

if TYPE_CHECKING:
    import pandas as pd

#: Floats in the tables carry 10 significant digits: what the data hold (a BVH frame time has
#: 6-7), without the binary tails (3.4333401999999995 is written 3.4333402).
FLOAT_FORMAT = "%.10g"


class Column(NamedTuple):
    """A column of the stride table: its name, the kind of its unit (`unit_of`), what it is."""

    name: str
    kind: str  # "", "frame", "s", "Hz", "%", "1", "fraction", "length", "speed"
    definition: str


def _per_limb(name: str, kind: str, definition: str) -> list[Column]:
    return [Column(name.format(k=k), kind, definition.format(k=k)) for k in LIMBS]


#: Every column, in the table's order (a batch puts ``file`` and ``individual`` first).
COLUMNS: tuple[Column, ...] = (
    Column("stride", "", "stride number in the clip, from 0"),
    Column("bout", "", "the bout the stride belongs to (blank: none)"),
    Column("gait", "", "Howell's gait (blank: see reason)"),
    Column("subtype", "", "Hildebrand's sub-type of a symmetrical gait by D (LSLC, ...)"),
    Column("speed_class", "", "walking (β ≥ 50) or running, for a pace or trot"),
    Column("steady", "", "one footfall per limb, period near its neighbours', no turn, ..."),
    Column("unsteady_reason", "", "each failed steadiness condition"),
    Column("reason", "", "why the stride has no gait (blank when it has one)"),
    Column("froude_note", "", "why its Froude number is far outside its gait's band for the "
           "body (the locomotion model; blank inside)"),
    Column("events", "", "lead changes and double footfalls in the stride"),
    Column("start_frame", "frame", "the reference limb's touchdown frame (first in contact)"),
    Column("end_frame", "frame", "the next one: the stride is [start_frame, end_frame)"),
    Column("start_s", "s", "start_frame / fps"),
    Column("end_s", "s", "end_frame / fps"),
    Column("start_time_s", "s", "the reference touchdown in continuous time (sub-frame)"),
    Column("period_s", "s", "T, from touchdown to touchdown in continuous time"),
    Column("stride_frequency_hz", "Hz", "1 / T"),
    Column("timing", "", "subframe (events between frames) or frames (a table's frames)"),
    Column("frame_pct", "%", "one frame in % of the stride: the resolution of β, D, lags"),
    Column("beta", "%", "β, the hind duty factor: mean of LH and RH"),
    Column("limb_phase", "%", "D = (td_LF − td_LH) / T mod 1"),
    Column("fore_phase", "%", "φ_F = (td_RF − td_LF) / T mod 1"),
    Column("hind_phase", "%", "φ_H = (td_RH − td_LH) / T mod 1"),
    Column("fore_lead", "", "the second fore foot to land, L or R (blank: symmetric)"),
    Column("hind_lead", "", "the second hind foot to land, L or R (blank: symmetric)"),
    Column("beats", "", "distinct footfall times (within 5% of the stride)"),
    Column("suspensions", "", "phases with no foot down"),
    Column("suspension_fraction", "1", "share of the stride with no foot down"),
    *_per_limb("duty_{k}", "fraction", "{k}'s stance duration / T"),
    Column("speed", "speed", "v: the girdle centre's travel over the stride / T"),
    Column("stride_length", "length", "λ: the girdle centre's travel over the stride"),
    Column("hip_height", "length", "h: the clip's hip height (standing, else the extended "
           "leg in stance; gait.body_size) that the dimensionless numbers use"),
    Column("hip_height_source", "", "how h was found: standing, moving or leg length"),
    Column("leg_length", "length", "the hind leg's length (segments; sacrum height for "
           "markers)"),
    Column("stance_hip_height", "length", "this stride's own hip height: the 90th percentile "
           "over its hind stance frames"),
    Column("froude", "1", "Fr = v² / (g h) (metric units only)"),
    Column("dimensionless_speed", "1", "v / √(g h) = √Fr"),
    Column("relative_stride_length", "1", "λ / h (Alexander: 2.3 Fr^0.3)"),
    Column("dimensionless_stride_frequency", "1", "f · √(h / g)"),
    Column("step_length_fore", "length", "LF print to the next RF print, along the travel"),
    Column("step_length_hind", "length", "LH print to the next RH print, along the travel (in "
           "a gallop it spans most of a stride)"),
    Column("step_width_fore", "length", "LF to RF print across the travel (base of support)"),
    Column("step_width_hind", "length", "LH to RH print across the travel"),
    Column("overreach_L", "length", "LH print ahead of the nearest LF print placed before it "
           "(or with it), along the travel"),
    Column("overreach_R", "length", "RH print ahead of the nearest RF print placed before it"),
    Column("symmetry_duty_fore", "%", "200 (duty_LF − duty_RF) / (duty_LF + duty_RF)"),
    Column("symmetry_duty_hind", "%", "200 (duty_LH − duty_RH) / (duty_LH + duty_RH)"),
    Column("symmetry_step_time_fore", "%", "200 (t_LR − t_RL) / (t_LR + t_RL), t_LR the time "
           "from LF to RF touchdown, t_RL the rest of the stride"),
    Column("symmetry_step_time_hind", "%", "the same for LH and RH"),
    *_per_limb("touchdown_{k}", "frame", "{k}'s touchdown frame in the stride"),
    *_per_limb("touchdown_s_{k}", "s", "{k}'s touchdown in continuous time"),
    *_per_limb("lift_off_s_{k}", "s", "{k}'s lift-off in continuous time"),
)
NAMES = tuple(c.name for c in COLUMNS)
#: The columns a batch puts first: which file, which animal, which stride.
KEYS = ("file", "individual", "stride")
#: Phases, which wrap at 100 %: summarised circularly.
CIRCULAR = ("limb_phase", "fore_phase", "hind_phase")
#: Instants in the clip and frame numbers: numbers, but nothing to average.
INSTANTS = tuple(c.name for c in COLUMNS if c.kind == "frame") + (
    "stride", "bout", "start_s", "end_s", "start_time_s") + tuple(
    f"{e}_{k}" for e in ("touchdown_s", "lift_off_s") for k in LIMBS)


def unit_of(kind: str, length_unit: str | None) -> str:
    """The unit of a column kind for data in ``length_unit``."""
    lu = length_unit or "units"
    return {"length": lu, "speed": f"{lu}/s", "fraction": "1 (fraction of the stride)"}.get(
        kind, kind)


def to_metres(frame: pd.DataFrame, length_unit: str | None) -> tuple[pd.DataFrame, str]:
    """``frame`` with its lengths and speeds in metres (and m/s) where ``length_unit`` is a
    length, and the unit its lengths are now in (the data's own where it is not: px)."""
    import pandas as pd

    from ..core.units import UNIT_TO_M

    scale = UNIT_TO_M.get(length_unit or "")
    if scale is None:
        return frame, length_unit or "unknown"
    out = frame.copy()
    for c in COLUMNS:
        if c.kind in ("length", "speed") and c.name in out.columns:
            out[c.name] = pd.to_numeric(out[c.name], errors="coerce") * scale
    return out, "m"


def _events_text(events: list[dict]) -> str | None:
    return "; ".join(e["reason"] for e in events) or None


def stride_frame(ga: GaitAnalysis, individual: str | None = None) -> pd.DataFrame:
    """One row per stride, the columns of `COLUMNS` in order; with ``individual`` (one animal of
    a multi-animal file) a first column names it, as in the support table."""
    import pandas as pd

    columns, rows = stride_rows(ga, individual)
    return pd.DataFrame(rows, columns=columns)


def stride_rows(ga: GaitAnalysis, individual: str | None = None) -> tuple[list[str], list[tuple]]:
    """`stride_frame`'s column names and rows (tuples), without pandas."""
    bout_of = {}
    for b_i, b in enumerate(ga.bouts):
        for s_i in range(b.first_stride, b.first_stride + b.strides):
            bout_of[s_i] = b_i
    source = None if ga.body is None else ga.body.source
    rows = []
    for i, s in enumerate(ga.strides):
        row = {
            "stride": i, "bout": bout_of.get(i), "gait": s.gait, "subtype": s.subtype,
            "speed_class": s.speed_class, "steady": s.steady,
            "unsteady_reason": s.unsteady_reason, "reason": s.reason,
            "froude_note": s.froude_note, "events": _events_text(s.events),
            "start_frame": s.start, "end_frame": s.end, "start_s": s.start / ga.fps,
            "end_s": s.end / ga.fps, "start_time_s": s.start_s, "period_s": s.period_s,
            "stride_frequency_hz": 1.0 / s.period_s if s.period_s else None,
            "timing": s.timing, "frame_pct": s.frame_pct, "beta": s.duty_hind,
            "limb_phase": s.limb_phase, "fore_phase": s.fore_phase, "hind_phase": s.hind_phase,
            "fore_lead": s.fore_lead, "hind_lead": s.hind_lead, "beats": s.beats,
            "suspensions": s.suspensions, "suspension_fraction": s.suspension_fraction,
            "speed": s.speed, "stride_length": s.stride_length, "hip_height": s.hip_height,
            "hip_height_source": source if s.hip_height is not None else None,
            "leg_length": s.leg_length, "stance_hip_height": s.stance_hip_height,
            "froude": s.froude, "dimensionless_speed": s.dimensionless_speed,
            "relative_stride_length": s.relative_stride_length,
            "dimensionless_stride_frequency": s.dimensionless_stride_frequency,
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
        rows.append(tuple(row.get(n) for n in NAMES))
    if individual is None:
        return list(NAMES), rows
    return ["individual", *NAMES], [(individual, *r) for r in rows]


def with_individual(doc: dict, individual: str | None) -> dict:
    """A classification's JSON (``GaitAnalysis.to_dict``) naming its animal: at the top and in
    every stride row, like the CSV's column (unchanged for a single-animal file)."""
    if individual is None:
        return doc
    return {**doc, "individual": individual,
            "strides": [{"individual": individual, **s} for s in doc.get("strides", [])]}


#: The units of the columns a batch adds, and of the support table's.
OTHER_UNITS = {"file": "", "individual": "", "fps_assumed": "", "units": "",
               "limb": "", "pattern": "", "touchdown_s": "s", "lift_off_s": "s"}


def stride_units(columns, length_unit: str | None) -> dict[str, str]:
    """The unit of every column of `stride_frame` ("" for counts, names and flags; lengths in
    ``length_unit``, the data's)."""
    kinds = {c.name: c.kind for c in COLUMNS}
    out = {}
    for c in columns:
        if c in kinds:
            out[c] = unit_of(kinds[c], length_unit)
        else:
            out[c] = OTHER_UNITS.get(c, "")
    return out


def units_path(path: str | Path) -> Path:
    """Where a table's units go: ``<name>.units.json`` beside it."""
    path = Path(path)
    return path.with_name(path.stem + ".units.json")


def write_units(path: str | Path, units: dict[str, str], **about) -> None:
    """``<name>.units.json`` beside the table ``path``: the unit of every column."""
    from .jsonutil import dumps

    with atomic_write(units_path(path)) as f:
        f.write(dumps({"table": Path(path).name, **about, "units": units}) + "\n")


def write_stride_table(ga: GaitAnalysis, path: str | Path, units: str | None = None,
                       individual: str | None = None) -> None:
    """The table and ``<name>.units.json`` beside it (the unit of every column: lengths in
    ``units``, the data's length unit); with ``individual``, its first column."""
    columns, rows = stride_rows(ga, individual)
    with atomic_write(path, "w", newline="") as f:
        write_rows(f, columns, rows, float_format=FLOAT_FORMAT)
    write_units(path, stride_units(columns, units), length_unit=units or "unknown")

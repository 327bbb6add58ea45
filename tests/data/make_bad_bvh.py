"""Writes the malformed BVH fixtures in ``bad/`` from one small valid file.

Run from this folder: ``python make_bad_bvh.py``. Each file breaks one rule; the tests check
that reading it fails with the line and the message given in ``EXPECTED`` in test_bvh_errors.py.
"""

from pathlib import Path

GOOD = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Leg
  {
    OFFSET 0 -10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 20 0 0 0 0 10 0 0
1 20 0 0 0 5 20 0 0
"""

BAD = {
    "no_hierarchy.bvh": GOOD.replace("HIERARCHY\n", ""),
    "no_motion.bvh": GOOD.split("MOTION")[0],
    "unclosed_brace.bvh": GOOD.replace("    }\n  }\n}\n", "    }\n  }\n"),
    "extra_brace.bvh": GOOD.replace("  }\n}\n", "  }\n}\n}\n"),
    "frames_too_many.bvh": GOOD.replace("Frames: 2", "Frames: 3"),
    "frames_too_few.bvh": GOOD.replace("Frames: 2", "Frames: 1"),
    "short_row.bvh": GOOD.replace("1 20 0 0 0 5 20 0 0", "1 20 0 0 0 5 20 0"),
    "long_row.bvh": GOOD.replace("1 20 0 0 0 5 20 0 0", "1 20 0 0 0 5 20 0 0 7"),
    "non_numeric.bvh": GOOD.replace("1 20 0 0 0 5 20 0 0", "1 20 0 0 abc 5 20 0 0"),
    "nan_value.bvh": GOOD.replace("1 20 0 0 0 5 20 0 0", "1 20 0 nan 0 5 20 0 0"),
    "inf_value.bvh": GOOD.replace("1 20 0 0 0 5 20 0 0", "1 20 0 0 0 5 inf 0 0"),
    "frame_time_zero.bvh": GOOD.replace("Frame Time: 0.0333333", "Frame Time: 0"),
    "frame_time_negative.bvh": GOOD.replace("Frame Time: 0.0333333", "Frame Time: -0.01"),
    "duplicate_name.bvh": GOOD.replace("JOINT Leg", "JOINT Hips"),
    "two_roots.bvh": GOOD.replace("MOTION", "ROOT Other\n{\n  OFFSET 0 0 0\n  CHANNELS 0\n}\nMOTION"),
    "bad_offset.bvh": GOOD.replace("OFFSET 0 -10 0\n    CHANNELS", "OFFSET 0 x 0\n    CHANNELS"),
    "bad_channel.bvh": GOOD.replace("Zrotation Xrotation Yrotation", "Zrotation Wrotation Yrotation"),
    "huge_frame_count.bvh": GOOD.replace("Frames: 2", "Frames: 999999999999"),
    "truncated.bvh": GOOD[: GOOD.index("1 20 0 0 0 5") + 7],
    "binary_junk.bvh": "HIERARCHY\nROOT \x00\xff\xfe junk\n",
}

if __name__ == "__main__":
    out = Path(__file__).parent / "bad"
    out.mkdir(exist_ok=True)
    (out / "good.bvh").write_text(GOOD)
    for name, text in BAD.items():
        (out / name).write_bytes(text.encode("latin-1"))

"""table.py DIR: the markdown table of the runs' summary.json files under DIR (one row per run)."""
import json
import sys
from pathlib import Path

KEYS = [("overlap_mean", "fg overlap mean", "{:.2f}"), ("frames_over_half", "frames > 0.5", "{}"),
        ("person_overlap_mean", "person overlap mean", "{:.2f}"), ("person_frames_over_half", "person > 0.5", "{}"),
        ("offset_window_px_mean", "pelvis-window offset mean px", "{:.1f}"),
        ("offset_window_px_max", "max px", "{:.1f}"), ("frames_offset_window_over_left_px", "frames > 20 px", "{}"),
        ("first_frame_offset_window_over_left_px", "first > 20 px", "{}"), ("first_frame_all_fallen", "all fallen at", "{}")]
print("| run | " + " | ".join(k[1] for k in KEYS) + " |")
print("|---" * (len(KEYS) + 1) + "|")
for path in sorted(Path(sys.argv[1]).glob("*/summary.json")):
    s = json.loads(path.read_text())
    cells = ["-" if s.get(k) is None else f.format(s[k]) for k, _, f in KEYS]
    print(f"| {path.parent.name} | " + " | ".join(cells) + " |")

#!/usr/bin/env python3
"""The house's layout rules, checked on the source tree (ctest `source_layout`):

1. One namespace per folder: every source file of a folder ends in the folder's namespace
   (io/core: the bare `reenact`, the vocabulary; a stage folder: reenact::<stage>; its detail/:
   reenact::<stage>::detail; pipeline/ and its rooms: reenact::pipeline).
2. Data flows one way: a folder includes only folders to its left in
   io/core, io, io/video, io/mocap, training, pose, behavior, appearance, pipeline/process,
   pipeline/render, pipeline/batch, pipeline/transfer, pipeline/cli
   (io/core may use io's npz for its file conversions; pipeline/main.cpp sits above all).
3. One pose track: outside pose/ nothing builds a PoseTracker (every command calls
   pose::track_video); tests and benches may.

Prints every violation with its file and line; exit 1 if there is one.
"""
import os
import re
import sys

ROOT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")
ORDER = ["io/core", "io", "io/video", "io/mocap", "training", "pose", "behavior", "appearance",
         "pipeline/process", "pipeline/render", "pipeline/batch", "pipeline/transfer", "pipeline/cli"]
ALLOWED_EXTRA = {("io/core", "io")}  # core's PoseSequence <-> npz conversions


def folder_of(path):
    d = os.path.dirname(path)
    return d[:-len("/detail")] if d.endswith("/detail") else d


def expected_namespace(path):
    d = os.path.dirname(path)
    detail = d.endswith("/detail")
    base = folder_of(path)
    if base == "io/core":
        ns = "reenact"
    elif base.startswith("io"):
        ns = "reenact::io"
    elif base.startswith("pipeline"):
        ns = "reenact::pipeline"
    else:
        ns = "reenact::" + base
    return ns + ("::detail" if detail else "")


def sources():
    for top in ("io", "training", "pose", "behavior", "appearance", "pipeline"):
        for dirpath, _, files in os.walk(os.path.join(ROOT, top)):
            for f in sorted(files):
                if f.endswith((".h", ".cpp")):
                    yield os.path.relpath(os.path.join(dirpath, f), ROOT)


def main():
    problems = []
    for rel in sources():
        text = open(os.path.join(ROOT, rel), encoding="utf-8").read()
        if rel == "pipeline/main.cpp":
            continue
        closes = re.findall(r"^}  // namespace ([\w:]+)$", text, re.M)
        want = expected_namespace(rel)
        if not closes or closes[-1] != want:
            problems.append(f"{rel}: its code is in namespace {closes[-1] if closes else '(none)'}, the folder's is {want}")
        me = folder_of(rel)
        for n, line in enumerate(text.splitlines(), 1):
            m = re.match(r'#include "([\w/]+)/[\w]+\.h"', line)
            if m:
                dep = m.group(1)
                dep = dep[:-len("/detail")] if dep.endswith("/detail") else dep
                if dep == me or dep.startswith("tests") or (me, dep) in ALLOWED_EXTRA:
                    continue
                if dep not in ORDER or me not in ORDER or ORDER.index(dep) > ORDER.index(me):
                    problems.append(f"{rel}:{n}: {me}/ includes {dep}/ (data flows {' -> '.join(ORDER)})")
            if not rel.startswith("pose/") and re.search(r"\bPoseTracker\s*[\w]*\s*[({]", line) and not line.lstrip().startswith("//"):
                problems.append(f"{rel}:{n}: builds its own PoseTracker; use pose::track_video (pose/video_track.h)")
    for p in problems:
        print(p)
    print(f"{len(problems)} layout problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

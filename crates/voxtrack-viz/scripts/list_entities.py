#!/usr/bin/env python3
"""Lists the entity paths of an .rrd file with an independent reader (rerun-sdk, Python).

    pip install rerun-sdk==0.36.3
    python3 crates/voxtrack-viz/scripts/list_entities.py FILE.rrd

Prints one line per entity: rows logged per frame (temporal) or static, the component
archetypes, and the timelines; exits non-zero when the file has no recording or no chunk.
"""
import collections
import sys

import rerun as rr
import rerun.experimental as rre


def main(path: str) -> int:
    reader = rre.RrdReader(path)
    recordings = reader.recordings()
    print(f"rerun-sdk {rr.__version__}: {path}: {len(recordings)} recording(s)")
    if not recordings:
        return 1
    rows = collections.Counter()
    static = collections.Counter()
    timelines = collections.defaultdict(set)
    columns = collections.defaultdict(set)
    chunks = 0
    for chunk in reader.stream():
        chunks += 1
        path_ = chunk.entity_path
        if chunk.is_static:
            static[path_] += chunk.num_rows
        else:
            rows[path_] += chunk.num_rows
        timelines[path_].update(chunk.timeline_names)
        for field in chunk.to_record_batch().schema:
            name = field.name
            if ":" in name and not name.startswith("rerun.controls"):
                columns[path_].add(name.split(":")[0])
    print(f"{chunks} chunks, {len(set(rows) | set(static))} entities")
    for path_ in sorted(set(rows) | set(static)):
        kind = " + ".join((["static"] if static[path_] else []) + ([f"{rows[path_]} rows"] if rows[path_] else []))
        arch = ",".join(sorted(columns[path_])) or "-"
        tl = ",".join(sorted(timelines[path_])) or "-"
        print(f"  {path_:<40} {kind:<17} {arch:<28} timelines: {tl}")
    return 0 if chunks else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))

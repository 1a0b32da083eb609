"""Prints every entity path of a rerun recording (.rrd), one per line, read with rerun-sdk."""
import sys

from rerun.experimental import RrdReader

paths = set()
for chunk in RrdReader(sys.argv[1]).stream():
    paths.add(str(chunk.entity_path))
for path in sorted(paths):
    print(path)

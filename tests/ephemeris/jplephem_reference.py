#!/usr/bin/env python3
"""Reference states from python3-jplephem (independent of aga_ephemeris) for the C++ tests.

Usage: jplephem_reference.py FILE COUNT
Prints, for every type 2 or 3 segment of FILE (jplephem reads no other type) and COUNT epochs
spread over its coverage, one line
    index center target et_tdb_s x y z vx vy vz     (km, km/s, in the segment's frame)
where index is the segment's position in the file (0-based).
Epochs are multiples of 675 s, so et/86400 = m/128 is exact in binary and the two-part
Julian date handed to jplephem (2451545.0, et/86400) carries no rounding.
"""
import sys

import numpy as np
from jplephem.spk import SPK

path, count = sys.argv[1], int(sys.argv[2])
kernel = SPK.open(path)
try:
    for index, seg in enumerate(kernel.segments):
        if seg.data_type not in (2, 3):
            continue
        start = seg.start_second
        stop = seg.end_second
        m0 = int(np.ceil(start / 675.0))
        m1 = int(np.floor(stop / 675.0))
        ms = np.unique(np.linspace(m0, m1, count).round().astype(np.int64))
        ms = ms[(ms * 675.0 >= start) & (ms * 675.0 <= stop)]
        tdb2 = ms / 128.0
        if seg.data_type == 3:
            # Type 3 carries velocity coefficients (km/s): take them, don't differentiate.
            out = np.asarray(seg.compute(2451545.0, tdb2)).reshape(6, -1)
            pos, vel = out[:3], out[3:6]
        else:
            pos, vel = seg.compute_and_differentiate(2451545.0, tdb2)
            pos = np.asarray(pos).reshape(3, -1)
            vel = np.asarray(vel).reshape(3, -1) / 86400.0
        for k, m in enumerate(ms):
            print(index, seg.center, seg.target, repr(float(m * 675.0)),
                  *[repr(float(x)) for x in pos[:, k]], *[repr(float(x)) for x in vel[:, k]])
finally:
    kernel.close()

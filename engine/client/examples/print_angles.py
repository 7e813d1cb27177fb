#!/usr/bin/env python3
"""Print hip, knee and ankle angles of a running rtmsk pipeline at 10 Hz.

    print_angles.py [instance] [seconds]

Needs the rtmsk_client module on PYTHONPATH (build/engine/client/python).
"""
import math
import sys
import time

import rtmsk_client

if len(sys.argv) > 1 and sys.argv[1] in ("--help", "-h"):
    print(__doc__)
    sys.exit(0)
instance = sys.argv[1] if len(sys.argv) > 1 else "rtmsk"
seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
try:
    reader = rtmsk_client.Reader(instance)
except rtmsk_client.NotRunning as e:
    sys.exit(f"print_angles: {e}")

wanted = [c for c in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l")
          if c in reader.coordinates]
columns = [reader.coordinates.index(c) for c in wanted]
print(f"model {reader.model_name}: " + "  ".join(f"{c:>14}" for c in wanted) + "   (deg)")
start = time.monotonic()
while reader.running and (seconds <= 0 or time.monotonic() - start < seconds):
    frame = reader.latest()
    if frame is not None:
        print(f"t={frame.time:7.3f} " + "  ".join(f"{math.degrees(frame.q[i]):14.2f}" for i in columns), flush=True)
    time.sleep(0.1)

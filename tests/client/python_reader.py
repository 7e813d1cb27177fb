"""Test helper: attach to a pipeline, write every frame as one line
"sequence time q..." (full precision) until the end of the stream.

    python_reader.py <instance> <output file> [hold seconds] [q | reactions | gait | markers]
A positive hold makes it sleep once attached, so a test can kill it mid-run.
With "reactions" the labels and values are the joint reactions' (9 per
reaction, flattened) and then the knee contacts'; with "gait" the feet's
names, and each foot's state (3) then its predicted load (9), flattened; with
"markers" the marker tasks' names, and their positions (3 each, NaN where
missing), the plates' loads (9 each) and their last contacts' start and end
(2 each), flattened."""
import sys
import time

import rtmsk_client

instance, path = sys.argv[1], sys.argv[2]
hold = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
field = sys.argv[4] if len(sys.argv) > 4 else "q"
deadline = time.monotonic() + 20
while True:
    try:
        reader = rtmsk_client.Reader(instance)
        break
    except rtmsk_client.NotRunning:
        if time.monotonic() > deadline:
            raise
        time.sleep(0.005)
with open(path, "w") as out:
    labels = {"q": reader.coordinates, "reactions": reader.reactions + reader.contacts, "gait": reader.feet, "markers": reader.markers}[field]
    out.write("labels " + " ".join(labels) + "\n")
    out.flush()
    if hold > 0:
        time.sleep(hold)
    while True:
        frame = reader.wait(2.0)
        if frame is None:
            if not reader.running:
                break
            continue
        if frame.end_of_stream:
            break
        if field == "q":
            values = list(frame.q)
        elif field == "reactions":
            values = list(frame.reactions.ravel()) + list(frame.contacts)
            assert frame.reactions.shape == (len(reader.reactions), 9)
        elif field == "markers":
            values = list(frame.markers.ravel()) + list(frame.plates.ravel()) + list(frame.plate_events.ravel())
            assert frame.markers.shape == (len(reader.markers), 3) and frame.plates.shape[1] == 9
            assert frame.plate_events.shape == (frame.plates.shape[0], 2)
        else:
            values = list(frame.gait.ravel()) + list(frame.foot_loads.ravel())
            assert frame.gait.shape == (2, 3) and frame.foot_loads.shape == (2, 9)
        assert not frame.q.flags.writeable
        line = f"{frame.sequence} {frame.time!r} " + " ".join(repr(float(v)) for v in values)
        if frame.intact():  # the slot was not reused while we formatted it
            out.write(line + "\n")
    out.write(f"missed {reader.missed}\n")

"""Test helper: attach to a pipeline, write every frame as one line
"sequence time q..." (full precision) until the end of the stream.

    python_reader.py <instance> <output file> [hold seconds] [q | reactions]
A positive hold makes it sleep once attached, so a test can kill it mid-run.
With "reactions" the labels and values are the joint reactions' (9 per
reaction, flattened) and then the knee contacts'."""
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
    labels = reader.coordinates if field == "q" else reader.reactions + reader.contacts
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
        values = list(frame.q) if field == "q" else list(frame.reactions.ravel()) + list(frame.contacts)
        assert not frame.q.flags.writeable
        if field != "q":
            assert frame.reactions.shape == (len(reader.reactions), 9)
        line = f"{frame.sequence} {frame.time!r} " + " ".join(repr(float(v)) for v in values)
        if frame.intact():  # the slot was not reused while we formatted it
            out.write(line + "\n")
    out.write(f"missed {reader.missed}\n")

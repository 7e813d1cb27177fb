#!/usr/bin/env python3
"""A TRC trial repeated N times end to end (frame numbers and times continued),
for measuring the offline tools' cost per frame on long trials:
    bench/long_trial.py subject01_walk1.trc 100 walk_x100.trc
"""
import sys


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    source, repeats, target = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    lines = open(source).read().split('\n')
    header, body = lines[:5], [l for l in lines[5:] if l.strip()]
    rate = float(header[2].split('\t')[0])
    fields = header[2].split('\t')
    fields[2] = fields[7] = str(len(body) * repeats)  # NumFrames, OrigNumFrames
    header[2] = '\t'.join(fields)
    with open(target, 'w') as out:
        out.write('\n'.join(header) + '\n')
        frame = 0
        for _ in range(repeats):
            for line in body:
                cells = line.split('\t')
                cells[0], cells[1] = str(frame + 1), '%.6f' % (frame / rate)
                out.write('\t'.join(cells) + '\n')
                frame += 1


if __name__ == '__main__':
    main()

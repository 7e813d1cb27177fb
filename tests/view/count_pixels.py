#!/usr/bin/env python3
"""Counts a screenshot's pixels of given colours inside given rectangles, so a
test can check what a page drew (not what it says it drew).

    count_pixels.py shot.png x,y,w,h=#rrggbb[~tolerance] [...]

prints, a line per query, the number of pixels in the rectangle whose every
channel is within the tolerance (default 30) of the colour. Reads the 8-bit RGB or RGBA,
non-interlaced PNGs that Chromium's --screenshot writes (Python's zlib only).
"""
import struct
import sys
import zlib


def read_png(path):
    data = open(path, 'rb').read()
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        sys.exit(f'{path}: not a PNG')
    pos, idat, width = 8, b'', 0
    while pos < len(data):
        length, kind = struct.unpack('>I4s', data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b'IHDR':
            width, height, depth, colour, _, _, interlace = struct.unpack('>IIBBBBB', body)
            if depth != 8 or colour not in (2, 6) or interlace:
                sys.exit(f'{path}: only 8-bit RGB/RGBA non-interlaced PNGs are read (depth {depth}, colour type {colour})')
            channels = 3 if colour == 2 else 4
        elif kind == b'IDAT':
            idat += body
        pos += 12 + length
    raw, stride = zlib.decompress(idat), width * channels
    rows, previous = [], bytearray(stride)
    for y in range(height):
        start = y * (stride + 1)
        kind, line = raw[start], bytearray(raw[start + 1:start + 1 + stride])
        for i in range(stride):
            left = line[i - channels] if i >= channels else 0
            up, corner = previous[i], previous[i - channels] if i >= channels else 0
            if kind == 1:
                line[i] = (line[i] + left) & 255
            elif kind == 2:
                line[i] = (line[i] + up) & 255
            elif kind == 3:
                line[i] = (line[i] + (left + up) // 2) & 255
            elif kind == 4:
                p = left + up - corner
                pa, pb, pc = abs(p - left), abs(p - up), abs(p - corner)
                line[i] = (line[i] + (left if pa <= pb and pa <= pc else up if pb <= pc else corner)) & 255
        rows.append(line)
        previous = line
    return width, height, channels, rows


def main():
    width, height, channels, rows = read_png(sys.argv[1])
    for query in sys.argv[2:]:
        rect, colour = query.split('=')
        colour, _, tolerance = colour.partition('~')
        tolerance = int(tolerance) if tolerance else 30
        x0, y0, w, h = (int(v) for v in rect.split(','))
        want = [int(colour.lstrip('#')[k:k + 2], 16) for k in (0, 2, 4)]
        count = 0
        for y in range(max(0, y0), min(height, y0 + h)):
            row = rows[y]
            for x in range(max(0, x0), min(width, x0 + w)):
                p = row[x * channels:x * channels + 3]
                if all(abs(p[k] - want[k]) <= tolerance for k in range(3)):
                    count += 1
        print(count)


main()

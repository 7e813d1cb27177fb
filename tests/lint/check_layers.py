#!/usr/bin/env python3
"""Checks every #include of engine/, shm/ and plugins/ against the layer
table of doc/design/layers.md: a file may include its own folder and any
folder of a lower layer; never another group of its own layer, never a
higher layer. Prints each include that breaks the order, with file and line.

    check_layers.py <source dir>
"""
import fnmatch
import os
import re
import sys

src = sys.argv[1]
os.chdir(src)
layers = []  # (layer number, [group patterns])
for line in open('doc/design/layers.md', encoding='utf-8'):
    m = re.match(r'\|\s*(\d+)\s*\|([^|]*)\|', line)
    if m:
        groups = [g.strip().strip('`').strip() for g in m.group(2).split(';')]
        layers.append((int(m.group(1)), [g for g in groups if g]))
if not layers:
    sys.exit('check_layers: no layer table in doc/design/layers.md')


def group_of(path):
    """The (layer, group) whose pattern names the file's folder."""
    best = None
    for number, groups in layers:
        for g in groups:
            if path == g or path.startswith(g + '/') or fnmatch.fnmatch(path, g + '/*'):
                # the most specific pattern wins: plugins/include before plugins/*
                score = len(g.replace('*', ''))
                if best is None or score > best[2]:
                    best = (number, g, score)
    return best[:2] if best else None


def resolve(include, source):
    for base in ('engine', '.', 'plugins/include', 'engine/client/include', os.path.dirname(source)):
        p = os.path.normpath(os.path.join(base, include))
        if os.path.isfile(p):
            return p
    return None


problems, checked = [], 0
unplaced = set()
for root in ('engine', 'shm', 'plugins'):
    for folder, _, files in os.walk(root):
        for name in files:
            if not name.endswith(('.cpp', '.hpp', '.h', '.c')):
                continue
            path = os.path.join(folder, name)
            here = group_of(path)
            if here is None:
                unplaced.add(folder)
                continue
            for number, line in enumerate(open(path, encoding='utf-8', errors='replace'), 1):
                m = re.match(r'\s*#\s*include\s+"([^"]+)"', line)
                if not m:
                    continue
                target = resolve(m.group(1), path)
                if target is None or not target.startswith(('engine/', 'shm/', 'plugins/')):
                    continue
                there = group_of(target)
                if there is None:
                    unplaced.add(os.path.dirname(target))
                    continue
                checked += 1
                if there[0] > here[0] or (there[0] == here[0] and there[1] != here[1]):
                    problems.append(f'{path}:{number}: includes {target}: layer {there[0]} ({there[1]}) from layer {here[0]} ({here[1]})')
for folder in sorted(unplaced):
    problems.append(f'{folder}: in no layer of doc/design/layers.md')
for p in problems:
    print(p)
if problems:
    sys.exit(f'check_layers: {len(problems)} include(s) against the layer order of doc/design/layers.md')
print(f'check_layers: all {checked} includes follow the {len(layers)} layers of doc/design/layers.md')

#!/usr/bin/env python3
"""Every key the pipeline file's reader knows is in doc/config.md's table,
and every key the table lists is one the reader knows: the page a user
writes a pipeline file from cannot fall behind the parser, or promise a key
it refuses.

The reader's keys are the quoted "section.key" arguments of its typed reads
in engine/pipeline/config.cpp (plus the top-level `instance`); the table's
are its rows, a row that starts with **[section]** opening that section.

    check_config_doc.py <source dir>
"""
import re
import sys

src = sys.argv[1]
code = open(f'{src}/engine/pipeline/config.cpp', encoding='utf-8').read()
known = set(re.findall(r'\br\.(?:text|path|number|integer|boolean|numbers|names|at|list|forEachEntry|table)\("([a-z_]+(?:\.[a-z_]+)?)"', code))
if '"instance"' in code:
    known.add('instance')
known = {k for k in known if '.' in k or k == 'instance'} | {k for k in known if k in ('cpus',)}

documented = set()
section = ''
for line in open(f'{src}/doc/config.md', encoding='utf-8'):
    if not line.startswith('| ') or line.startswith('| Key') or line.startswith('|---'):
        continue
    first = line.split('|')[1]
    opened = re.match(r'\s*\*\*\[([a-z_.]+)\]\*\*', first)
    if opened:
        section = opened.group(1)
        if section in ('driver.options', 'cpus'):  # a table of the user's keys, read whole
            documented.add(section)
            continue
    for key in re.findall(r'`([a-z_]+)`', first):
        documented.add(f'{section}.{key}' if section else key)

problems = [f'doc/config.md does not document {k!r} (engine/pipeline/config.cpp reads it)' for k in sorted(known - documented)]
problems += [f'doc/config.md documents {k!r}, which engine/pipeline/config.cpp does not read' for k in sorted(documented - known)]
for p in problems:
    print(p)
if problems:
    sys.exit(1)
print(f'check_config_doc: the {len(known)} keys of the pipeline file are documented, and nothing else')

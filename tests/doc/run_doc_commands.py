#!/usr/bin/env python3
"""Runs every command the README and doc/ quote, so a documented command
cannot silently break.

A page's fenced blocks marked ```sh are run, in order, in one bash session
per page (so a block sees the files and variables of the blocks before it),
in a fresh scratch folder, with the build's rtmsk first on the PATH and the
shared data at $RTMSK_DATA. Any command that fails fails the page, naming
the page and the block's line. Commands a page leaves running in the
background (a looped replay, `rtmsk view`) get SIGINT when the page ends, as
Ctrl-C would, and must then stop by themselves.

Two other kinds of block:
  ```sh ci      the README's two commands: CI runs them itself (.ci/run calls
                .ci/test, which runs .ci/setup); checked that it still does.
  ```sh lab-pc  commands for a lab PC (root, the boot loader, the cameras'
                network): checked for bash syntax, and every `rtmsk ...` line
                for options its command knows (`rtmsk <command> --help`).
Other fences (```text, ```toml) are shown, not run.

    run_doc_commands.py <source dir> <build dir> <data dir> [page.md ...]
"""
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time

src, build, data = (os.path.abspath(a) for a in sys.argv[1:4])
wanted = sys.argv[4:]
os.chdir(src)
pages = ['README.md'] + sorted('doc/' + f for f in os.listdir('doc') if f.endswith('.md')) + sorted(
    'doc/design/' + f for f in os.listdir('doc/design') if f.endswith('.md'))
if wanted:
    pages = [p for p in pages if p in wanted or os.path.basename(p) in wanted]
rtmsk = os.path.join(build, 'bin', 'rtmsk')
page_timeout = float(os.environ.get('RTMSK_DOC_TIMEOUT', '600'))


def blocks(page):
    """(kind, first line number, text) of each fenced block."""
    out, kind, start, lines = [], None, 0, []
    for number, line in enumerate(open(page, encoding='utf-8'), 1):
        fence = re.match(r'^```(.*)$', line.rstrip('\n'))
        if fence and kind is None:
            kind, start, lines = fence.group(1).strip() or 'plain', number + 1, []
        elif fence:
            out.append((kind, start, ''.join(lines)))
            kind = None
        elif kind is not None:
            lines.append(line)
    return out


def options_of(command):
    """The options `rtmsk <command> --help` lists."""
    help_text = subprocess.run([rtmsk, command, '--help'], capture_output=True, text=True).stdout
    return set(re.findall(r'^  (--[a-z-]+)', help_text, re.M)) | {'--help', '--version'}


problems = []


def check_lab_pc(page, start, text):
    syntax = subprocess.run(['bash', '-n'], input=text, capture_output=True, text=True)
    if syntax.returncode != 0:
        problems.append(f'{page}:{start}: not valid bash: {syntax.stderr.strip()}')
    for offset, line in enumerate(text.splitlines()):
        words = shlex.split(line, comments=True) if line.strip() else []
        for i, w in enumerate(words):
            if os.path.basename(w) != 'rtmsk' or i + 1 >= len(words):
                continue
            command = words[i + 1]
            known = options_of(command)
            if len(known) <= 2 and command not in ('help', 'version', '--version'):
                problems.append(f'{page}:{start + offset}: rtmsk has no command {command!r}')
            for option in (x for x in words[i + 2:] if x.startswith('--')):
                if option not in known:
                    problems.append(f'{page}:{start + offset}: rtmsk {command} has no option {option}')
            break


def check_ci(page, start, text):
    run = open('.ci/run').read()
    test = open('.ci/test').read()
    for line in text.splitlines():
        cmd = line.split('#')[0].strip()
        if cmd == 'bash .ci/test' and not re.search(r'(\.ci/|/)test\b', run):
            problems.append(f'{page}:{start}: .ci/run no longer runs .ci/test')
        if cmd == 'bash .ci/setup' and '.ci/setup' not in test:
            problems.append(f'{page}:{start}: .ci/test no longer runs .ci/setup')


def run_page(page, runnable):
    work = os.path.join(build, 'doc-commands', page.replace('/', '_').replace('.md', ''))
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    script = ['set -euo pipefail', 'shopt -s expand_aliases']
    for start, text in runnable:
        script.append(f'echo "=== {page}:{start}" >&2')
        script.append(text)
    # What the page left running stops as Ctrl-C would stop it: each must end by itself.
    script.append('for job in $(jobs -p); do kill -INT "$job" 2>/dev/null || true; done')
    script.append('for job in $(jobs -p); do wait "$job" || { echo "a background command of the page failed (exit $?)" >&2; exit 1; }; done')
    env = dict(os.environ, PATH=os.path.join(build, 'bin') + os.pathsep + os.environ['PATH'], RTMSK_DATA=data, RTMSK_SOURCE=src)
    started = time.monotonic()
    log_path = os.path.join(work, 'commands.log')
    with open(log_path, 'w') as log:
        proc = subprocess.Popen(['bash', '-c', '\n'.join(script)], cwd=work, env=env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        try:
            rc = proc.wait(timeout=page_timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            rc = 'timeout'
    seconds = time.monotonic() - started
    # Nothing the page started may outlive it.
    subprocess.run(['pkill', '-KILL', '-s', str(proc.pid)], capture_output=True)
    if rc != 0:
        tail = open(log_path).read()[-4000:]
        last = re.findall(r'=== (\S+)', tail)
        problems.append(f'{page}: failed ({rc}) in the block at {last[-1] if last else "?"} after {seconds:.0f} s; the end of its output:\n{tail}')
    else:
        print(f'{page}: {len(runnable)} block(s) ran in {seconds:.1f} s')


for page in pages:
    runnable = []
    for kind, start, text in blocks(page):
        if kind == 'sh':
            runnable.append((start, text))
        elif kind == 'sh lab-pc':
            check_lab_pc(page, start, text)
        elif kind == 'sh ci':
            check_ci(page, start, text)
        elif kind.startswith('sh'):
            problems.append(f'{page}:{start}: unknown block kind ```{kind} (sh, sh ci, sh lab-pc)')
    if runnable:
        run_page(page, runnable)
for p in problems:
    print(p)
if problems:
    sys.exit(f'run_doc_commands: {len(problems)} documented command(s) failed')
print(f'run_doc_commands: every command of {len(pages)} page(s) ran or checked')

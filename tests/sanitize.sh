#!/usr/bin/env bash
# The unit tests (CTest label "unit") built again with AddressSanitizer and
# UndefinedBehaviorSanitizer in build-asan/, and run, then the muscle paths
# (wrapping's geometry), static optimisation and the IK numerics (the tree
# Cholesky's index arithmetic) against their references.
# Any report fails the run. (test_no_alloc counts allocations with its own malloc and
# test_shm_tsan uses ThreadSanitizer, so neither is part of this build.)
#   tests/sanitize.sh
set -euo pipefail
cd "$(dirname "$0")/.."
export RTMSK_DATA="${RTMSK_DATA:-$(cd .. && pwd)/shared/data}"
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRTMSK_SANITIZE=address,undefined \
  -DRTMSK_BUILD_BENCH=OFF -DRTMSK_BUILD_PYTHON=OFF -DRTMSK_BUILD_VIEW=OFF >/dev/null
cmake --build build-asan -j "$(nproc)" --target test_function test_io test_bad_input test_shm shm_peer test_plugins test_clock_alignment \
  test_muscle_paths test_static_optimization test_ik_numerics
# handle_segv=0: one test expects a peer to die of SIGSEGV (a write into a
# read-only mapping); ASan would turn that into its own report and exit code.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:handle_segv=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan -L unit --output-on-failure -j "$(nproc)"
for t in test_muscle_paths test_static_optimization test_ik_numerics; do
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 "build-asan/tests/$t" --gtest_brief=1
done

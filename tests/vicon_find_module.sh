#!/bin/bash
# cmake/FindViconDataStreamSDK.cmake against a fake SDK layout as Vicon ships
# it (header + library in one folder), and against none.
set -eu
source_dir=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/sdk"
touch "$work/sdk/DataStreamClient.h"
echo 'int rtmsk_fake_vicon_sdk;' > "$work/fake.c"
cc -shared -o "$work/sdk/libViconDataStreamSDK_CPP.so" "$work/fake.c"

out=$(cmake -S "$source_dir/tests/vicon_find" -B "$work/found" -DRTMSK_SOURCE_DIR="$source_dir" -DViconDataStreamSDK_ROOT="$work/sdk" 2>&1) \
  || { echo "$out"; echo "FAIL: the SDK at $work/sdk was not found"; exit 1; }
grep -q "Vicon::DataStreamSDK -> $work/sdk/libViconDataStreamSDK_CPP.so" <<<"$out" || { echo "$out"; echo "FAIL: wrong library"; exit 1; }

if out=$(env -u ViconDataStreamSDK_ROOT cmake -S "$source_dir/tests/vicon_find" -B "$work/missing" -DRTMSK_SOURCE_DIR="$source_dir" 2>&1); then
  echo "$out"; echo "FAIL: configured without an SDK"; exit 1
fi
grep -q "download it from vicon.com" <<<"$out" || { echo "$out"; echo "FAIL: no message saying what to install"; exit 1; }
echo "find module: found the fake SDK, and refused a missing one with the install hint"

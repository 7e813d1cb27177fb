#!/usr/bin/env bash
# The installed rtmsk as a lab PC gets it: install into a temporary prefix,
# move that prefix (so nothing can point back at the build tree or the
# original prefix), run `rtmsk demo` from it, build the C example from
# outside the source tree against the installed CMake package, and build the
# Debian package and check what it holds.
#   install_check.sh <source dir> <build dir>
set -euo pipefail
src=$1 build=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

cmake --install "$build" --prefix "$work/prefix" >/dev/null
mv "$work/prefix" "$work/moved"
prefix="$work/moved"
if grep -q -- "$build" "$prefix/bin/rtmsk"; then echo "install_check: the binary names the build tree $build" >&2; exit 1; fi
"$prefix/bin/rtmsk" demo --seconds 1 --workers 1 --instance "install$$" --out-dir "$work/demo" > "$work/demo.log" 2>&1 ||
  { cat "$work/demo.log"; echo "install_check: the installed rtmsk demo failed" >&2; exit 1; }
grep -q "joint angles recovered" "$work/demo.log" || { cat "$work/demo.log"; exit 1; }
echo "install_check: rtmsk demo ran from a moved prefix"

mkdir -p "$work/lab"
cp "$src/engine/client/examples/c_reader.c" "$work/lab/"
cat > "$work/lab/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.25)
project(lab_feedback C CXX)
find_package(rtmsk 0.2 REQUIRED)
add_executable(c_reader c_reader.c)
target_link_libraries(c_reader PRIVATE rtmsk::client)
CMAKE
cmake -S "$work/lab" -B "$work/lab/build" -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
cmake --build "$work/lab/build" >/dev/null
grep -q usage <<<"$("$work/lab/build/c_reader" --help)"
said=$("$work/lab/build/c_reader" "nothing$$" 2>&1 || true)
grep -q "no rtmsk pipeline" <<<"$said" || { echo "install_check: c_reader did not say no pipeline runs: $said" >&2; exit 1; }
echo "install_check: a program outside the tree found rtmsk::client with find_package(rtmsk)"

(cd "$build" && cpack -G DEB -B "$work/deb" >/dev/null)
deb=$(ls "$work"/deb/*.deb)
contents=$(dpkg-deb -c "$deb")
for f in ./usr/bin/rtmsk ./usr/lib/rtmsk/plugins/rtmsk_driver_synthetic.so ./usr/lib/rtmsk/plugins/rtmsk_driver_file_replay.so \
         ./usr/lib/rtmsk/plugins/rtmsk_driver_c3d_replay.so ./usr/share/rtmsk/models/rtmsk_demo.osim ./usr/include/rtmsk/driver.h \
         ./usr/include/rtmsk/client.h ./usr/include/rtmsk/reader.hpp ./usr/include/rtmsk/frame_layout.hpp \
         ./usr/lib/cmake/rtmsk/rtmsk-config.cmake ./usr/lib/python3/dist-packages/rtmsk_client \
         ./usr/lib/systemd/system/rtmsk@.service ./usr/share/rtmsk/examples/lab.toml.example; do
  grep -q -- " $f" <<<"$contents" || { echo "install_check: $(basename "$deb") lacks $f" >&2; echo "$contents" >&2; exit 1; }
done
dpkg-deb -f "$deb" Depends
echo "install_check: $(basename "$deb") holds the CLI, plugins, demo model, headers, CMake package, Python module and systemd unit"
# The example deployment file is a pipeline file rtmsk accepts (its model
# aside); on a PC with fewer than 8 CPUs its [cpus] are refused by name.
"$prefix/bin/rtmsk" doctor "$prefix/share/rtmsk/examples/lab.toml.example" > "$work/doctor.log" 2>&1 || true
grep -q "blocking problem(s)\|'cpus.acquisition': CPU 2 does not exist" "$work/doctor.log" ||
  { cat "$work/doctor.log"; echo "install_check: rtmsk doctor could not read lab.toml.example" >&2; exit 1; }
echo "install_check: rtmsk doctor reads the installed lab.toml.example"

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
version=$("$prefix/bin/rtmsk" --version)
grep -qE '^rtmsk [0-9]+\.[0-9]+\.[0-9]+ \(git [0-9a-f]{7,}(-dirty)?\)$' <<<"$version" || { echo "install_check: rtmsk --version said: $version" >&2; exit 1; }
echo "install_check: the installed rtmsk --version: $version"
"$prefix/bin/rtmsk" demo --seconds 1 --workers 1 --instance "install$$" --out-dir "$work/demo" > "$work/demo.log" 2>&1 ||
  { cat "$work/demo.log"; echo "install_check: the installed rtmsk demo failed" >&2; exit 1; }
grep -q "joint angles recovered" "$work/demo.log" || { cat "$work/demo.log"; exit 1; }
echo "install_check: rtmsk demo ran from a moved prefix"

mkdir -p "$work/lab"
cp "$src/engine/client/examples/c_reader.c" "$work/lab/"
cat > "$work/lab/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.25)
project(lab_feedback C)  # a pure-C project: the client library carries its C++ runtime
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
for f in ./usr/bin/rtmsk ./usr/share/man/man1/rtmsk.1.gz ./usr/share/doc/rtmsk/README.md ./usr/lib/rtmsk/plugins/rtmsk_driver_synthetic.so ./usr/lib/rtmsk/plugins/rtmsk_driver_file_replay.so \
         ./usr/lib/rtmsk/plugins/rtmsk_driver_c3d_replay.so ./usr/share/rtmsk/models/rtmsk_demo.osim ./usr/include/rtmsk/driver.h \
         ./usr/include/rtmsk/client.h ./usr/include/rtmsk/reader.hpp ./usr/include/rtmsk/frame_layout.hpp \
         ./usr/lib/cmake/rtmsk/rtmsk-config.cmake ./usr/lib/python3/dist-packages/rtmsk_client \
         ./usr/lib/systemd/system/rtmsk@.service ./usr/share/rtmsk/examples/lab.toml.example; do
  grep -q -- " $f" <<<"$contents" || { echo "install_check: $(basename "$deb") lacks $f" >&2; echo "$contents" >&2; exit 1; }
done
depends=$(dpkg-deb -f "$deb" Depends)
echo "install_check: Depends: $depends"
grep -q "python3-numpy" <<<"$depends" || { echo "install_check: the .deb's Depends lack python3-numpy (the Python module imports it)" >&2; exit 1; }
grep -q "libjs-three" <<<"$depends" || { echo "install_check: the .deb's Depends lack libjs-three (rtmsk view's 3D panel serves it)" >&2; exit 1; }
[ "$(basename "$deb")" = "rtmsk_$(dpkg-deb -f "$deb" Version)_$(dpkg-deb -f "$deb" Architecture).deb" ] ||
  { echo "install_check: the .deb is named $(basename "$deb"), not Debian's name" >&2; exit 1; }
# What the package's files say exists must: the systemd unit names man:rtmsk(1) and the README.
dpkg-deb -x "$deb" "$work/root"
for f in usr/share/man/man1/rtmsk.1.gz usr/share/doc/rtmsk/README.md usr/share/doc/rtmsk/doc/config.md; do
  [ -f "$work/root/$f" ] || { echo "install_check: $(basename "$deb") lacks /$f" >&2; exit 1; }
done
man_text=$(MANWIDTH=100 man -l "$work/root/usr/share/man/man1/rtmsk.1.gz" 2>&1)
grep -q "rtmsk - real-time musculoskeletal engine" <<<"$man_text" && grep -q "inverse kinematics" <<<"$man_text" ||
  { echo "install_check: man rtmsk did not render: $man_text" >&2; exit 1; }
echo "install_check: man rtmsk renders from the package"
echo "install_check: $(basename "$deb") holds the CLI, plugins, demo model, headers, CMake package, Python module and systemd unit"
# The example deployment file is a pipeline file rtmsk accepts (its model
# aside); on a PC with fewer than 8 CPUs its [cpus] are refused by name.
"$prefix/bin/rtmsk" doctor "$prefix/share/rtmsk/examples/lab.toml.example" > "$work/doctor.log" 2>&1 || true
grep -q "blocking problem(s)\|'cpus.acquisition': CPU 2 does not exist" "$work/doctor.log" ||
  { cat "$work/doctor.log"; echo "install_check: rtmsk doctor could not read lab.toml.example" >&2; exit 1; }
echo "install_check: rtmsk doctor reads the installed lab.toml.example"

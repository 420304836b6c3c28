#!/usr/bin/env bash
# Prepares, on this machine, what benchmarks/gpu.sh needs on the GPU machine (run from the
# project root; everything lands in git-ignored folders):
#   .whl/     MuJoCo / MJX / moocore wheels for Python 3.12 (../shared/tools/device-wheels.sh),
#             without the rendering wheels, so that it and .part0 fit one call (64 MiB)
#   .part0/ .part1/   warp-lang 1.19.0 unpacked without examples/tests, tar | xz -9e (~98 MB),
#             split in two (first 41 MiB, rest <= 62 MiB)
# Then three device calls on the same warm machine (each < 10 min; see gpu.sh's header):
#   carry [.whl, .part0]: bash benchmarks/gpu.sh part 0 figures-jax
#   carry [.part1]:       bash benchmarks/gpu.sh part 1 warp-native
#   no carry:             bash benchmarks/gpu.sh warp-rest
# and here: python benchmarks/throughput.py --append-json FILE, for each returned JSON.
set -euo pipefail
tools=${TOOLS:-../shared/tools}
bash "$tools/device-wheels.sh" warp-lang==1.19.0
for d in /.whl-big/ /.stash/; do grep -qx "$d" .git/info/exclude || echo "$d" >> .git/info/exclude; done
mkdir -p .whl-big
mv .whl/warp_lang-*.whl .whl/mujoco_studio-*.whl .whl/pyopengl-*.whl .whl/glfw-*.whl .whl-big/
tmp=$(mktemp -d)
( cd "$tmp" && python3 -m zipfile -e "$OLDPWD"/.whl-big/warp_lang-*.whl . \
  && rm -rf warp/examples warp/tests && tar cf - . | xz -9e -T0 > "$OLDPWD/.whl-big/warp.tar.xz" )
rm -rf "$tmp"
bash "$tools/split-for-carry.sh" .whl-big/warp.tar.xz 41 62
du -sh .whl .part0 .part1

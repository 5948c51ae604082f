#!/usr/bin/env bash
# Fetch, on a machine with network, the wheels that the GPU check needs beyond what the GPU
# machines ship (Python 3.12 with jax 0.11.2 + its CUDA 13 plugin, numpy, scipy, xarray, optax,
# matplotlib, pyyaml), into experiments/gpu/wheels/ (git-ignored; about 20 MiB, under the 64 MiB
# that travels with the working tree).  Usage, from the repository root:
#
#     bash experiments/gpu/fetch_wheels.sh [PYTHON]     # PYTHON: any python with pip (default python3)
set -euo pipefail
cd "$(dirname "$0")"
py=${1:-python3}
rm -rf wheels && mkdir wheels
# sphjax's own dependencies that the machines lack (trimesh, netCDF4 and rich are imported lazily,
# but the tests write netCDF and build coasts), the test runner, and setuptools + wheel to install
# sphjax itself without network
pkgs=(pydantic pydantic-core annotated-types typing-inspection typing-extensions
      netCDF4 cftime certifi trimesh rtree networkx filelock rich markdown-it-py mdurl pygments
      meshio
      pytest pluggy iniconfig packaging hypothesis sortedcontainers attrs
      setuptools wheel)
"$py" -m pip download --quiet --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
    --abi cp312 --abi abi3 --abi none --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64 \
    --platform manylinux2014_x86_64 --platform any -d wheels "${pkgs[@]}"
ls wheels | sed 's/^/  /'
du -sh wheels

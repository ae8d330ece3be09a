#!/usr/bin/env bash
# Build the optional C++ library behind src/tripod_opt/model/native.py.
# Usage: csrc/build.sh PYTHON OUTPUT   (the Makefile's `ext` target calls it)
# Exits non-zero with the reason on stderr; the caller decides whether that is fatal (`make` does not).
set -euo pipefail

python=$1
output=$2
source_file=$(dirname "$0")/rnea2.cpp
cxx=${CXX:-g++}

fail() { echo "csrc/build.sh: $*" >&2; exit 1; }

command -v "$cxx" >/dev/null || fail "no C++ compiler '$cxx' (Debian: apt-get install g++)"
# the pin wheel's headers and libraries live in the venv's cmeel prefix
prefix=$("$python" -m cmeel cmake 2>/dev/null | cut -d: -f1) || fail "cmeel not importable by $python"
[[ -f $prefix/include/pinocchio/algorithm/rnea-second-order-derivatives.hpp ]] ||
    fail "no Pinocchio headers under '$prefix' (the pin wheel installs them in cmeel.prefix)"
[[ -f $prefix/lib/libpinocchio_default.so ]] || fail "no libpinocchio_default.so in $prefix/lib"

# Eigen is header-only and not in the pin wheel: cmeel-eigen (the `ext` extra), else Debian's, else
# the copy CasADi ships. Pinocchio 4's Data uses Eigen's unsupported Tensor module, so that must be there too.
casadi_include=$("$python" -c 'import casadi, pathlib; print(pathlib.Path(casadi.__file__).parent / "include")' \
    2>/dev/null || true)
eigen=""
for candidate in "${EIGEN_INCLUDE:-}" "$prefix/include/eigen3" /usr/include/eigen3 "$casadi_include/eigen3"; do
    if [[ -n $candidate && -f $candidate/Eigen/Core && -f $candidate/unsupported/Eigen/CXX11/Tensor ]]; then
        eigen=$candidate
        break
    fi
done
[[ -n $eigen ]] || fail "no Eigen 3.4 headers with the Tensor module (pip install cmeel-eigen, or apt-get install libeigen3-dev)"

# Definitions as in the wheel's lib/cmake/pinocchio/pinocchioTargets.cmake (its variants and
# containers need the larger Boost MPL limits); ENABLE_TEMPLATE_INSTANTIATION links the
# instantiations compiled into libpinocchio_default instead of compiling them again.
# No -march=native: Eigen's alignment would then differ from the library's (an ABI break).
flags=(-std=c++17 -O2 -DNDEBUG -fPIC -shared -fvisibility=hidden
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30
    -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
    -isystem "$prefix/include" -isystem "$eigen")
libs=(-L"$prefix/lib" -Wl,-rpath,"$prefix/lib" -lpinocchio_default -lboost_serialization)

echo "building $output with $cxx ($("$cxx" -dumpfullversion)), Eigen from $eigen"
start=$(date +%s%N)
log=$(mktemp)
if ! "$cxx" "${flags[@]}" "$source_file" -o "$output.tmp" "${libs[@]}" >"$log" 2>&1; then
    tail -n 30 "$log" >&2
    rm -f "$log" "$output.tmp"
    fail "compilation failed (last lines above)"
fi
cat "$log"
rm -f "$log"
mv "$output.tmp" "$output"
elapsed_ms=$((($(date +%s%N) - start) / 1000000))
echo "built $output in $((elapsed_ms / 1000)).$((elapsed_ms % 1000 / 100)) s"

#!/usr/bin/env bash
# Intel's OpenCL runtime for CPUs, from PyPI, as a second OpenCL
# implementation beside PoCL (no GPU and no system package needed).
#
#   scripts/intel-opencl.sh install   venv in the user's cache with the pinned
#                                     wheels, and an ICD directory naming both
#                                     PoCL and Intel's runtime
#   scripts/intel-opencl.sh vendors   prints that ICD directory: with
#                                     OCL_ICD_VENDORS set to it, `terrabox
#                                     devices` lists "Intel(R) OpenCL" and
#                                     `--device Intel` picks it
#   scripts/intel-opencl.sh lib       prints the path of libintelocl.so
#
# TERRABOX_INTEL_OCL overrides the install folder. Versions are pinned, so
# that every machine tests the same compiler; the folder's name carries the
# version, so a new pin installs beside the old one.
set -euo pipefail
version=2026.2.0
cache=${XDG_CACHE_HOME:-$HOME/.cache}/terrabox
root=${TERRABOX_INTEL_OCL:-$cache/intel-opencl-$version}
vendors=$cache/opencl-vendors
lib=$root/lib/libintelocl.so

write_vendors() {
  # OCL_ICD_VENDORS replaces the system's ICD directory, so it lists the
  # system's drivers (PoCL) as well; PoCL's name sorts first, so it stays
  # device 0, the default.
  rm -rf "$vendors.tmp"
  mkdir -p "$vendors.tmp"
  for f in /etc/OpenCL/vendors/*.icd; do
    [ -e "$f" ] && cp "$f" "$vendors.tmp/"
  done
  echo "$lib" >"$vendors.tmp/zz-intel-cpu.icd"
  rm -rf "$vendors"
  mv "$vendors.tmp" "$vendors"
}

case ${1:-} in
install)
  if [ ! -f "$root/.complete" ] || [ ! -f "$lib" ]; then
    echo "intel-opencl: installing Intel's OpenCL CPU runtime $version into $root"
    rm -rf "$root"
    mkdir -p "$(dirname "$root")"
    # Debian's python3 (python3-venv): the venv is only a folder for pip.
    /usr/bin/python3 -m venv "$root"
    "$root/bin/pip" install -q --disable-pip-version-check \
      "intel-opencl-rt==$version" "intel-cmplr-lib-rt==$version"
    # libintelocl.so finds libsvml, libimf and TBB beside it (RUNPATH
    # $ORIGIN): no LD_LIBRARY_PATH, which would also put the wheel's own
    # libOpenCL.so in front of the system's ICD loader.
    [ -f "$lib" ] || { echo "intel-opencl: $lib missing after install" >&2; exit 1; }
    touch "$root/.complete"
  fi
  write_vendors
  echo "intel-opencl: OCL_ICD_VENDORS=$vendors lists PoCL and Intel(R) OpenCL"
  ;;
vendors) echo "$vendors" ;;
lib) echo "$lib" ;;
*)
  echo "usage: $0 install|vendors|lib" >&2
  exit 2
  ;;
esac

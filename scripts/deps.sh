# Sourced by scripts/test and scripts/demo: the Debian packages this project needs, and
# ensure_packages, which installs the missing ones (as root) or prints the command (otherwise).
INCLINO_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libeigen3-dev libmodbus-dev libssl-dev zlib1g-dev libcli11-dev nlohmann-json3-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  can-utils socat mbpoll iproute2 kmod cpio
  python3-can python3-canmatrix python3-pymodbus
  qemu-system-x86 busybox-static
)

ensure_packages() {
  local missing=() p
  for p in "${INCLINO_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
  done
  # scripts/with-vcan asks apt which kernel package to boot: the lists must be there.
  local need_lists=0
  apt-cache depends linux-image-amd64 2>/dev/null | grep -q 'Depends: linux-image-[0-9]' || need_lists=1
  if [ ${#missing[@]} -eq 0 ] && [ $need_lists -eq 0 ]; then
    return 0
  fi
  if [ "$(id -u)" != 0 ]; then
    echo "missing Debian packages: ${missing[*]:-(none; the package lists are stale)}" >&2
    echo "run: sudo apt-get update && sudo apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  echo "== installing: ${missing[*]:-(package lists only)}"
  apt-get update -q
  if [ ${#missing[@]} -gt 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}"
  fi
}

# configure_build DIR [CMAKE ARGS...]: configure DIR with Ninja unless it is configured already.
# A folder configured by another generator (a hand-run `cmake -S . -B build` uses Makefiles)
# stops here with what to do, instead of failing inside CMake.
configure_build() {
  local dir=$1
  shift
  if [ -f "$dir/CMakeCache.txt" ]; then
    local gen
    gen=$(sed -n 's/^CMAKE_GENERATOR:INTERNAL=//p' "$dir/CMakeCache.txt")
    if [ "$gen" != Ninja ]; then
      echo "$dir/ was configured with the '$gen' generator; these scripts build with Ninja." >&2
      echo "Remove it (rm -rf $dir) and run again, or build your own folder by hand:" >&2
      echo "  cmake -S . -B $dir-make && cmake --build $dir-make" >&2
      exit 2
    fi
    [ -f "$dir/build.ninja" ] && return 0
  fi
  cmake -S . -B "$dir" -G Ninja "$@"
}

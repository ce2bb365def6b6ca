# Sourced by scripts/test and scripts/demo: the Debian packages this project needs, and
# ensure_packages, which installs the missing ones (as root) or prints the command (otherwise).
# Installed without their Recommends (QEMU's would bring a GUI, GStreamer and speech data): what
# a test needs is named here, Recommended or not.
INCLINO_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libeigen3-dev libmodbus-dev libssl-dev zlib1g-dev libcli11-dev nlohmann-json3-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  can-utils socat mbpoll iproute2 kmod cpio
  python3-can python3-canmatrix python3-pymodbus python3-junitparser
  python3-serial-asyncio # pymodbus's serial server (bench/modbus_bench.py): only Recommended by it
  qemu-system-x86 busybox-static
  make python3 # node-gyp builds node-crc, the native addon of npm canopen (the CANopen master tests)
  # scripts/fuzz: clang 14 with its runtime (libFuzzer, ASan, UBSan: only Recommended by clang,
  # so named here) and llvm-symbolizer (llvm) for the sanitizers' stack traces.
  clang libclang-rt-14-dev llvm
)
# node and npm for the node-canopen master tests: Debian's packages (node 18, npm 9), only where this
# machine has none (a preinstalled node, e.g. NodeSource's, stays); libnode-dev gives node-gyp the
# headers of Debian's node (/usr/include/nodejs), so nothing is downloaded from nodejs.org.
command -v node >/dev/null 2>&1 || INCLINO_PACKAGES+=(nodejs libnode-dev)
command -v npm >/dev/null 2>&1 || INCLINO_PACKAGES+=(npm)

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
    echo "run: sudo apt-get update && sudo apt-get install -y --no-install-recommends ${missing[*]}" >&2
    exit 1
  fi
  echo "== installing: ${missing[*]:-(package lists only)}"
  apt-get update -q
  if [ ${#missing[@]} -gt 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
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

# ensure_npm_canopen DIR: npm canopen (tests/device_vcan/canopen/package.json, every version pinned by
# its package-lock.json) installed with `npm ci` into DIR/node_modules, on this machine: the vcan VM
# mounts it read-only and never runs npm. The allowScripts field of package.json lets npm 11 build
# node-crc's addon (npm 9 ignores the field and runs install scripts anyway). Done again only when
# the package files changed or canopen does not load; returns 1 (with what failed) otherwise.
ensure_npm_canopen() {
  local dir=$1 src
  src="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/tests/device_vcan/canopen"
  # node-canopen's calculateCrc is CRC-16/XMODEM in node-crc's addon: 0x31C3 for "123456789".
  local check="const c = require('canopen'); const v = c.calculateCrc(Buffer.from('123456789'));
if (v !== 0x31c3) { console.error('canopen loads but its CRC gives 0x' + v.toString(16)); process.exit(1); }"
  if cmp -s "$src/package.json" "$dir/package.json" && cmp -s "$src/package-lock.json" "$dir/package-lock.json" &&
    (cd "$dir" && node -e "$check") >/dev/null 2>&1; then
    return 0
  fi
  echo "== npm ci: canopen for the CANopen master tests, into $dir"
  mkdir -p "$dir" && cp "$src/package.json" "$src/package-lock.json" "$dir/" || return 1
  if ! (cd "$dir" && npm ci --no-audit --no-fund); then
    echo "npm ci in $dir failed (node-crc needs g++, make, python3 and node's headers)" >&2
    return 1
  fi
  if ! (cd "$dir" && node -e "$check"); then
    echo "npm ci in $dir finished, but require('canopen') or its CRC (node-crc's addon) fails" >&2
    return 1
  fi
}

#!/usr/bin/env bash
# scripts/vcan-netns (run where vcan exists: in scripts/with-vcan): CMD gets its own vcan0 and
# vcan1, up, shown in /sys/class/net; frames sent in another namespace (one made inside, B) do not
# reach a candump in this one (A), which sees its own; B does not see A's interfaces; the exit
# status is CMD's.
set -uo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
ns="$repo/scripts/vcan-netns"
fail() { echo "FAIL: $*" >&2; exit 1; }
cd "$(mktemp -d)" || fail "no temporary folder"

"$ns" sh -c 'test -d /sys/class/net/vcan0 && test -d /sys/class/net/vcan1 &&
             ip link show vcan0 | grep -q ",UP" && ip link show vcan1 | grep -q ",UP"' ||
  fail "vcan0/vcan1 missing or down in the namespace"
"$ns" sh -c 'exit 7'
[ $? = 7 ] || fail "the exit status is not the command's"

# In A: candump takes two frames; B sends 0x5A5 then A sends 0x1A1, over and over, until
# candump has its two. Were the namespaces one bus, a 0x5A5 would be among them.
out=$("$ns" bash -c '
  ns=$1
  ip link add dev marker type vcan || exit 3
  candump -L -n 2 vcan0 > dump.txt & pid=$!
  for i in $(seq 1 400); do
    kill -0 $pid 2>/dev/null || break
    "$ns" sh -c "cansend vcan0 5A5#01; test ! -e /sys/class/net/marker" || echo "B saw A"
    cansend vcan0 1A1#02
  done
  wait $pid; cat dump.txt' _ "$ns" 2>&1)
[ "$(grep -c '1A1#02' <<<"$out")" = 2 ] || fail "A did not see its own two frames: $out"
grep -q "5A5" <<<"$out" && fail "A saw B's frame: $out"
grep -q "B saw A" <<<"$out" && fail "B saw A's interface: $out"
echo "vcan-netns: own interfaces, frames stay in their namespace, exit status passed through"

# Sourced by the tests that use multicast across processes: a private network namespace with
# multicast on its loopback, so nothing is ever sent off this host (udpm URLs use ttl=0).
#   maploc_enter_netns "$@"   re-executes the calling script inside `unshare --net` (once); exits
#                             77 (ctest: skipped) when no namespace can be created here
#   maploc_netns_multicast    lo up, multicast on, 224.0.0.0/4 routed to lo
#   maploc_netns_big_buffers  the namespace's socket receive buffers raised to 32 MB
maploc_enter_netns() {
  [ "${MAPLOC_IN_NETNS:-}" = 1 ] && return 0
  if ! unshare --net true 2>/dev/null; then
    echo "SKIP: cannot create a network namespace here (needs root or unprivileged user namespaces)"
    exit 77
  fi
  exec unshare --net env MAPLOC_IN_NETNS=1 bash "$0" "$@"
}
maploc_netns_multicast() {
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo
}
maploc_netns_big_buffers() {
  # A stereo pair is ~0.9 MB (14 datagrams): with the default 208 kB receive buffer whole frames
  # are lost (lcm-proj/lcm#501). The namespace has its own net.core limits: raise them here.
  sysctl -q -w net.core.rmem_max=33554432 net.core.rmem_default=33554432 2>/dev/null ||
    echo "note: cannot raise net.core.rmem_* in this namespace; large frames may be lost"
}

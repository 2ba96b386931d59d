#!/usr/bin/env bash
# Writes a Cyclone DDS configuration for Perch from environment variables:
#
#   deploy/docker/cyclone-config.sh OUT.xml
#
#   PERCH_INTERFACE   network interface to use: a name (lo, eth0, ens3) or "auto" (the
#                     first usable non-loopback interface; what a container or pod wants).
#                     Default: auto.
#   PERCH_PEERS       hosts to send discovery to, separated by commas or spaces: addresses
#                     or DNS names (the coordinator's service name in a cluster). 127.0.0.1
#                     is always added so a `perch` client in the same container finds it.
#   PERCH_MAX_PARTICIPANT_INDEX  participants per host that discovery probes (default 100)
#
# Multicast is always off (AllowMulticast false): clusters and container networks have no
# multicast, and unicast discovery to named peers is what works everywhere. With
# ParticipantIndex auto every process on a host takes the next free port pair, so any
# number of workers share one host.
set -euo pipefail

out=${1:?usage: cyclone-config.sh OUT.xml}
iface=${PERCH_INTERFACE:-auto}
max_index=${PERCH_MAX_PARTICIPANT_INDEX:-100}

fail() { echo "cyclone-config.sh: $*" >&2; exit 2; }

# Values go into XML attributes: accept only characters a name or address can have, so
# nothing needs escaping and a typo is caught here, not as a Cyclone parse error.
[[ "$iface" =~ ^[A-Za-z0-9._:-]+$ ]] ||
  fail "PERCH_INTERFACE='$iface' is not an interface name (e.g. lo, eth0, or auto)"
[[ "$max_index" =~ ^[0-9]+$ ]] && [ "$max_index" -ge 1 ] && [ "$max_index" -le 120 ] ||
  fail "PERCH_MAX_PARTICIPANT_INDEX='$max_index' must be a number from 1 to 120"

peers=()
peer_list=${PERCH_PEERS:-}
for p in ${peer_list//,/ }; do
  [[ "$p" =~ ^[A-Za-z0-9._:-]+$ ]] ||
    fail "PERCH_PEERS: '$p' is not a host name or address (separate peers with commas)"
  peers+=("$p")
done
have_local=0
for p in "${peers[@]+"${peers[@]}"}"; do [ "$p" = 127.0.0.1 ] && have_local=1; done
[ "$have_local" = 1 ] || peers+=(127.0.0.1)

if [ "$iface" = auto ]; then
  iface_xml='<NetworkInterface autodetermine="true"/>'
else
  iface_xml="<NetworkInterface name=\"$iface\"/>"
fi

tmp="$out.tmp.$$"
{
  cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by deploy/docker/cyclone-config.sh: interface $iface, unicast peers only. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        $iface_xml
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>$max_index</MaxAutoParticipantIndex>
      <Peers>
XML
  for p in "${peers[@]}"; do printf '        <Peer address="%s"/>\n' "$p"; done
  cat <<XML
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
XML
} >"$tmp"
mv "$tmp" "$out"

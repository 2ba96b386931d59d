#!/usr/bin/env bash
# make-lab-pki.sh: the DDS Security material of a Perch lab, with openssl only.
#
#   deploy/security/make-lab-pki.sh OUTDIR [--workers N | --workers "name name ..."]
#       [--clients "name ..."] [--coordinators "name ..."] [--days N] [--domains MIN-MAX]
#       [--data-protection ENCRYPT|SIGN] [--rtps-protection ENCRYPT|SIGN|NONE]
#       [--org NAME] [--template FILE]
#     Creates OUTDIR/ca (one lab CA: it is both the identity CA and the permissions CA),
#     the signed governance document, an empty CRL and one identity per name (role from the
#     option). Idempotent: an existing CA, governance and identity are kept as they are (run
#     it again to add names; the governance is re-signed only if its options changed).
#     Another OUTDIR is another, unrelated CA (what the intruder tests use).
#
#   deploy/security/make-lab-pki.sh OUTDIR --add ROLE NAME [--days N]
#       [--not-before YYYYMMDDHHMMSSZ] [--not-after YYYYMMDDHHMMSSZ]
#       [--publish "topic ..."] [--subscribe "topic ..."] [--template FILE]
#     Issues (or re-issues: renewal, new key) one identity of ROLE (coordinator, worker,
#     client) with the existing CA. --not-before/--not-after set the certificate's validity
#     (e.g. an already expired one for a test); --publish/--subscribe replace the role's
#     topics (e.g. a worker that may not publish results; "topic@pattern" for partitions,
#     "{name}" in a pattern stands for NAME: perch_assignments@w/{name}/*).
#
#   deploy/security/make-lab-pki.sh OUTDIR --revoke NAME
#     Revokes NAME's certificate and rewrites OUTDIR/ca/crl.pem and every identity's copy.
#     Copy crl.pem to every host and restart its processes: Cyclone reads it at start.
#
# What every identity directory OUTDIR/identities/NAME holds, and what to copy to the host
# that runs it: README.md next to this script. The CA key (OUTDIR/ca/ca.key) never leaves
# the machine that runs this script.
set -euo pipefail
set -f  # no globbing: partition patterns such as w-* are data

die() { echo "make-lab-pki.sh: $*" >&2; exit 2; }
here=$(cd "$(dirname "$0")" && pwd)

[[ $# -ge 1 ]] || die "usage: make-lab-pki.sh OUTDIR [options] (see the header of this script)"
if [[ $1 == -h || $1 == --help ]]; then sed -n '2,29p' "$0"; exit 0; fi
out=$1; shift
[[ $out != -* ]] || die "the first argument is the output directory"

workers="worker-1 worker-2"
clients="client-1"
coordinators="coordinator"
days=365
domains="0-230"
data_protection="ENCRYPT"
rtps_protection="ENCRYPT"
org="Perch Lab"
template="$here/secure-loopback.xml.in"
add_role="" add_name="" revoke_name="" not_before="" not_after="" publish="" subscribe=""
custom_topics=0 gov_option=""
# Debian 12's libddsc0debian keeps the plugins off the loader path: configs use full paths.
plugin_dir=${PERCH_DDS_SECURITY_PLUGIN_DIR:-/usr/lib/x86_64-linux-gnu/libddsc0debian}

while [[ $# -gt 0 ]]; do
  case $1 in
    --workers|--clients|--coordinators|--days|--domains|--data-protection|--rtps-protection|\
    --org|--template|--revoke|--not-before|--not-after|--publish|--subscribe)
      [[ $# -ge 2 ]] || die "$1 needs a value" ;;
  esac
  case $1 in
    --workers)
      if [[ $2 =~ ^[0-9]+$ ]]; then workers=$(seq -f "worker-%g" 1 "$2" | tr '\n' ' '); else workers=$2; fi
      shift 2 ;;
    --clients) clients=$2; shift 2 ;;
    --coordinators) coordinators=$2; shift 2 ;;
    --days) days=$2; shift 2 ;;
    --domains) domains=$2; gov_option=$1; shift 2 ;;
    --data-protection) data_protection=$2; gov_option=$1; shift 2 ;;
    --rtps-protection) rtps_protection=$2; gov_option=$1; shift 2 ;;
    --org) org=$2; gov_option=$1; shift 2 ;;
    --template) template=$2; shift 2 ;;
    --add) [[ $# -ge 3 ]] || die "--add needs ROLE NAME"; add_role=$2; add_name=$3; shift 3 ;;
    --revoke) revoke_name=$2; shift 2 ;;
    --not-before) not_before=$2; shift 2 ;;
    --not-after) not_after=$2; shift 2 ;;
    --publish) publish=$2; custom_topics=1; shift 2 ;;
    --subscribe) subscribe=$2; custom_topics=1; shift 2 ;;
    -h|--help) sed -n '2,29p' "$0"; exit 0 ;;
    *) die "unknown option $1 (see --help)" ;;
  esac
done

command -v openssl >/dev/null || die "openssl is not installed (apt-get install openssl)"
mkdir -p "$out"
out=$(cd "$out" && pwd)
ca="$out/ca"

# The lab-wide settings (governance, subject names) are fixed when the CA is made; --add and
# --revoke reuse them, so an identity added later matches the governance it is given.
if [[ -n $add_role || -n $revoke_name ]]; then
  [[ -f $ca/settings ]] || die "$ca/settings does not exist: create the PKI first (without --add/--revoke)"
  [[ -z $gov_option ]] || die "$gov_option applies to the whole lab: not with --add/--revoke (run without them)"
  # shellcheck source=/dev/null
  source "$ca/settings"
fi

[[ $domains =~ ^([0-9]+)-([0-9]+)$ ]] || die "--domains wants MIN-MAX, e.g. 0-230"
dmin=${BASH_REMATCH[1]} dmax=${BASH_REMATCH[2]}
# DDSI's port mapping (7400 + 250 x domain id) leaves UDP ports for domain ids 0..232 only.
(( dmin <= dmax && dmax <= 232 )) || die "--domains: MIN <= MAX <= 232"
[[ $days =~ ^[0-9]+$ && $days -gt 0 ]] || die "--days wants a positive number of days"
case $data_protection in ENCRYPT|SIGN) ;; *) die "--data-protection is ENCRYPT or SIGN" ;; esac
case $rtps_protection in ENCRYPT|SIGN|NONE) ;; *) die "--rtps-protection is ENCRYPT, SIGN or NONE" ;; esac
[[ -r $template ]] || die "$template: cannot read the Cyclone configuration template (--template)"
for d in "$not_before" "$not_after"; do
  [[ -z $d || $d =~ ^[0-9]{14}Z$ ]] || die "dates are YYYYMMDDHHMMSSZ (UTC), e.g. 20250101000000Z"
done
valid_name() { [[ $1 =~ ^[A-Za-z0-9][A-Za-z0-9._-]*$ ]] || die "'$1': names are letters, digits, . _ -"; }
[[ $org =~ ^[A-Za-z0-9\ ._-]+$ ]] || die "--org: letters, digits, spaces, . _ -"
utc() { date -u -d "@$(( $(date -u +%s) + $1 ))" +%Y%m%d%H%M%SZ; }  # utc SECONDS-FROM-NOW
iso() { local d=$1; echo "${d:0:4}-${d:4:2}-${d:6:2}T${d:8:2}:${d:10:2}:${d:12:2}"; }

umask 077

# --- the lab CA (identity CA = permissions CA) ------------------------------------------
if [[ ! -f $ca/ca.pem ]]; then
  mkdir -p "$ca/issued"
  : > "$ca/index.txt"
  echo 1000 > "$ca/serial"
  echo 1000 > "$ca/crlnumber"
  cat > "$ca/ca.cnf" <<CNF
# openssl ca configuration of the lab CA (make-lab-pki.sh)
[ ca ]
default_ca = lab_ca
[ lab_ca ]
dir              = $ca
database         = \$dir/index.txt
serial           = \$dir/serial
crlnumber        = \$dir/crlnumber
new_certs_dir    = \$dir/issued
certificate      = \$dir/ca.pem
private_key      = \$dir/ca.key
default_md       = sha256
default_crl_days = 3650
policy           = policy_any
unique_subject   = no
copy_extensions  = none
x509_extensions  = identity_ext
[ policy_any ]
organizationName = supplied
commonName       = supplied
[ identity_ext ]
basicConstraints       = critical, CA:FALSE
keyUsage               = critical, digitalSignature, keyAgreement
subjectKeyIdentifier   = hash
authorityKeyIdentifier = keyid
[ req ]
distinguished_name = req_dn
prompt = no
[ req_dn ]
O  = $org
CN = $org CA
[ ca_ext ]
basicConstraints       = critical, CA:TRUE
keyUsage               = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier   = hash
CNF
  openssl ecparam -name prime256v1 -genkey -noout -out "$ca/ca.key" 2>/dev/null
  openssl req -new -x509 -config "$ca/ca.cnf" -extensions ca_ext -key "$ca/ca.key" \
    -days $((days * 10)) -sha256 -out "$ca/ca.pem"
  chmod 644 "$ca/ca.pem"
  echo "created the lab CA: $ca/ca.pem (key $ca/ca.key: keep it on this machine)"
fi
if [[ ! -f $ca/settings ]]; then
  printf 'domains=%q\ndata_protection=%q\nrtps_protection=%q\norg=%q\n' \
    "$domains" "$data_protection" "$rtps_protection" "$org" > "$ca/settings"
fi

# --- revocation list (Cyclone reads <CRL> when a participant is created) -----------------
make_crl() {
  openssl ca -config "$ca/ca.cnf" -gencrl -out "$ca/crl.pem" 2>"$ca/crl.log" \
    || { cat "$ca/crl.log" >&2; die "openssl ca -gencrl failed"; }
  rm -f "$ca/crl.log"
  chmod 644 "$ca/crl.pem"
}
[[ -f $ca/crl.pem ]] || make_crl

# --- governance (signed by the permissions CA = the lab CA) -------------------------------
# Every Perch topic: read and write access control, data encrypted (or signed), discovery
# and liveliness of its endpoints protected. The domain: unauthenticated participants
# refused, joining needs a valid permissions document, builtin discovery and liveliness
# traffic encrypted and (by default) every RTPS message protected as a whole.
gov="$out/governance.xml"
if [[ -z $add_role && -z $revoke_name ]]; then
  if [[ $data_protection == ENCRYPT ]]; then meta=ENCRYPT; else meta=SIGN; fi
  cat > "$gov.new" <<GOV
<?xml version="1.0" encoding="UTF-8"?>
<!-- Perch lab governance (make-lab-pki.sh). Signed copy: governance.p7s. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>$dmin</min><max>$dmax</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>$rtps_protection</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>perch_*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$meta</metadata_protection_kind>
          <data_protection_kind>$data_protection</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
GOV
  if [[ -f $out/governance.p7s ]] && cmp -s "$gov.new" "$gov"; then
    rm -f "$gov.new"
  else
    mv "$gov.new" "$gov"
    openssl smime -sign -in "$gov" -text -out "$out/governance.p7s" \
      -signer "$ca/ca.pem" -inkey "$ca/ca.key"
    chmod 644 "$gov" "$out/governance.p7s"
    echo "signed the governance: $out/governance.p7s"
  fi
fi
[[ -f $out/governance.p7s ]] || die "$out/governance.p7s is missing: run without --add/--revoke first"

# --- identities --------------------------------------------------------------------------
# The topics of service/transport/dds_bus.cc (kTopics) and who uses them (PROTOCOL.md).
# "name@pattern" is granted in the partitions matching pattern only, a plain name in the
# default partition only. Each worker has partitions of its own, named after its identity
# (the certificate's CN): it reads its assignments in w/NAME/<worker id> and writes its
# results in r/NAME/<worker id>, and no other identity may do either ('/' cannot occur in a
# name, so w/NAME/* matches no other identity's partitions). The coordinator writes
# assignments in w/* and reads results in r/*.
role_publish() {  # role_publish ROLE NAME
  case $1 in
    coordinator) echo "perch_coordinator perch_sweeps perch_assignments@w/* perch_replies" ;;
    worker) echo "perch_worker_status perch_results@r/$2/*" ;;
    client) echo "perch_requests" ;;
  esac
}
role_subscribe() {  # role_subscribe ROLE NAME
  case $1 in
    coordinator) echo "perch_worker_status perch_results@r/* perch_requests" ;;
    worker) echo "perch_coordinator perch_sweeps perch_assignments@w/$2/*" ;;
    client) echo "perch_replies" ;;
  esac
}

xml_criteria() {  # xml_criteria publish|subscribe "topic topic@pattern ..."
  local kind=$1 t name part
  for t in $2; do
    name=${t%%@*}
    part=""
    [[ $t == *@* ]] && part=${t#*@}
    echo "        <$kind>"
    echo "          <topics><topic>$name</topic></topics>"
    # No <partitions>: the default partition only (DDS Security 1.1, 9.4.1.3.2.3.1.4).
    [[ -z $part ]] || echo "          <partitions><partition>$part</partition></partitions>"
    echo "        </$kind>"
  done
}

# The public files every host needs beside its identity (a host gets its directory).
refresh_public() {  # refresh_public DIR
  cp "$ca/ca.pem" "$1/ca.pem"
  cp "$out/governance.p7s" "$1/governance.p7s"
  cp "$ca/crl.pem" "$1/crl.pem"
  chmod 644 "$1/ca.pem" "$1/governance.p7s" "$1/crl.pem"
}

issue() {  # issue ROLE NAME
  local role=$1 name=$2 dir pub sub nb na pnb pna
  valid_name "$name"
  case $role in coordinator|worker|client) ;; *) die "unknown role '$role' (coordinator, worker, client)" ;; esac
  dir="$out/identities/$name"
  mkdir -p "$dir"
  pub=$(role_publish "$role" "$name") sub=$(role_subscribe "$role" "$name")
  # Custom topics: "{name}" stands for NAME (e.g. perch_assignments@w/{name}/*).
  if [[ $custom_topics == 1 ]]; then pub=${publish//\{name\}/$name} sub=${subscribe//\{name\}/$name}; fi

  # Key and certificate (EC P-256: the builtin PKI-DH plugin takes it, and RSA-2048).
  # Valid from an hour ago, so that a host whose clock is a little behind accepts it.
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/key.pem" 2>/dev/null
  openssl req -new -key "$dir/key.pem" -subj "/O=$org/CN=$name" -out "$dir/cert.csr"
  nb=${not_before:-$(utc -3600)}
  na=${not_after:-$(utc $((days * 86400)))}
  openssl ca -batch -notext -config "$ca/ca.cnf" -in "$dir/cert.csr" -out "$dir/cert.pem" \
    -startdate "$nb" -enddate "$na" 2>"$dir/ca.log" || { cat "$dir/ca.log" >&2; die "openssl ca failed for $name"; }
  rm -f "$dir/cert.csr" "$dir/ca.log"

  # The grant is valid from an hour ago for --days, whatever the certificate's dates: an
  # expired certificate must be refused by authentication on its own.
  pnb=$(utc -3600) pna=$(utc $((days * 86400)))
  {
    cat <<PERM
<?xml version="1.0" encoding="UTF-8"?>
<!-- Perch lab permissions of $name ($role), make-lab-pki.sh. Signed copy: permissions.p7s. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>CN=$name,O=$org</subject_name>
      <validity>
        <not_before>$(iso "$pnb")</not_before>
        <not_after>$(iso "$pna")</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range><min>$dmin</min><max>$dmax</max></id_range>
        </domains>
PERM
    xml_criteria publish "$pub"
    xml_criteria subscribe "$sub"
    cat <<PERM
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
PERM
  } > "$dir/permissions.xml"
  openssl smime -sign -in "$dir/permissions.xml" -text -out "$dir/permissions.p7s" \
    -signer "$ca/ca.pem" -inkey "$ca/ca.key"

  refresh_public "$dir"
  sed -e "s|@PLUGIN_DIR@|$plugin_dir|g" -e "s|@IDENTITY_DIR@|$dir|g" "$template" > "$dir/cyclonedds.xml"
  echo "$role" > "$dir/role"
  chmod 600 "$dir/key.pem"
  chmod 644 "$dir/cert.pem" "$dir/permissions.xml" "$dir/permissions.p7s" "$dir/cyclonedds.xml" "$dir/role"
  chmod 755 "$dir"
  echo "issued $role $name: $dir (certificate $(iso "$nb") .. $(iso "$na") UTC)"
}

chmod 755 "$out"
mkdir -p "$out/identities"
chmod 755 "$out/identities"
if [[ -n $revoke_name ]]; then
  valid_name "$revoke_name"
  cert="$out/identities/$revoke_name/cert.pem"
  [[ -f $cert ]] || die "$cert: no such identity to revoke"
  openssl ca -config "$ca/ca.cnf" -revoke "$cert" 2>"$ca/revoke.log" \
    || { cat "$ca/revoke.log" >&2; die "openssl ca -revoke failed for $revoke_name"; }
  rm -f "$ca/revoke.log"
  make_crl
  echo "revoked $revoke_name (serial $(openssl x509 -in "$cert" -noout -serial | cut -d= -f2)): $ca/crl.pem"
elif [[ -n $add_role ]]; then
  issue "$add_role" "$add_name"
else
  for role in coordinator worker client; do
    case $role in coordinator) names=$coordinators ;; worker) names=$workers ;; *) names=$clients ;; esac
    for n in $names; do
      if [[ -f $out/identities/$n/cert.pem ]]; then
        echo "kept $n: $out/identities/$n (re-issue with --add $role $n)"
      else
        issue "$role" "$n"
      fi
    done
  done
fi
# Every identity gets the current governance and CRL (cheap, and keeps directories in step).
set +f  # the one glob of this script
for dir in "$out"/identities/*/; do
  if [[ -f $dir/cert.pem ]]; then refresh_public "${dir%/}"; fi
done

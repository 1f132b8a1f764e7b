#!/usr/bin/env bash
# The Debian packages' checks (tools/run test, after tools/run package):
#   1. lintian: no errors (warnings are printed);
#   2. systemd-analyze verify on the packaged unit, where systemd is installed: no complaint at all (it exits 0 on
#      an unknown key or a bad value, so its output counts); only ExecStart's path points at the unpacked binary;
#   3. a clean Debian 12 root (mmdebstrap, minbase, with the packages' dependencies; cached as a tarball in
#      CACHE_DIR, so a rerun unpacks it in seconds): the packages install with dpkg alone; the system user legcal
#      and /var/lib/legcal exist; `legcald --check-config` passes with the installed configuration, as the service
#      user; legcald starts as that user and `legcal devices` reaches it over the control socket; every program
#      answers --version with the package's version; the bash completion completes a subcommand; removal leaves
#      only the state directory, the conffile and the systemd enablement state that dpkg and deb-systemd-helper
#      keep until purge; purge leaves nothing of the package (the system user stays, as in Debian).
# usage: check.sh CACHE_DIR LEGCAL.deb LEGCAL-LAB.deb
set -euo pipefail
cache="$1" main_deb="$(realpath "$2")" lab_deb="$(realpath "$3")"
t0=$SECONDS
step() { printf '[package check %ds] %s\n' $((SECONDS - t0)) "$*"; }
fail() { echo "FAIL: $*" >&2; exit 1; }
work="$(mktemp -d)"
daemon_pid=""
cleanup() {
  [ -n "$daemon_pid" ] && kill "$daemon_pid" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 143' INT TERM
version="$(dpkg-deb -f "$main_deb" Version)"

step "lintian $(basename "$main_deb") $(basename "$lab_deb")"
rc=0
out="$(lintian --fail-on error --tag-display-limit 0 "$main_deb" "$lab_deb" 2>&1)" || rc=$?
grep -v 'running with root privileges is not recommended' <<<"$out" || true
[ "$rc" -eq 0 ] || fail "lintian reports errors (exit $rc)"

mkdir "$work/stage"
dpkg-deb -x "$main_deb" "$work/stage"
if command -v systemd-analyze >/dev/null; then
  step "systemd-analyze verify legcald.service"
  sed "s|^ExecStart=/usr/bin/|ExecStart=$work/stage/usr/bin/|" "$work/stage/usr/lib/systemd/system/legcald.service" \
    >"$work/legcald.service"
  out="$(MANPATH="$work/stage/usr/share/man" systemd-analyze verify "$work/legcald.service" 2>&1)" ||
    fail "systemd-analyze verify: $out"
  [ -z "$out" ] || fail "systemd-analyze verify complains: $out"
else
  step "systemd-analyze verify: skipped (systemd is not installed here)"
fi

if [ "$(id -u)" -ne 0 ]; then
  step "clean-root installation: skipped (needs root for the chroot)"
  exit 0
fi
# The root's extra packages: the dependencies the packages name (first of any alternatives, without versions).
deps="$( (dpkg-deb -f "$main_deb" Depends; echo ,; dpkg-deb -f "$lab_deb" Depends) | tr ',' '\n' |
  sed -e 's/|.*//' -e 's/(.*)//' -e 's/ //g' | grep . | sort -u | paste -sd, -)"
tarball="$cache/bookworm-minbase-$(printf '%s' "$deps" | sha256sum | cut -c1-16).tar"
if [ ! -f "$tarball" ]; then
  step "making the clean root (mmdebstrap bookworm minbase + $deps) into $tarball"
  mkdir -p "$cache"
  # The machine's own Debian sources where it has them, else mmdebstrap's default mirror.
  sources=()
  for s in /etc/apt/sources.list.d/debian.sources /etc/apt/sources.list; do
    if [ -s "$s" ] && grep -qs bookworm "$s"; then
      sources=("$s")
      break
    fi
  done
  mmdebstrap --quiet --variant=minbase --mode=root --format=tar --include="$deps" bookworm "$tarball.tmp" \
    "${sources[@]}" </dev/null || fail "mmdebstrap failed"
  mv "$tarball.tmp" "$tarball"
fi
root="$work/root"
mkdir "$root"
step "unpacking the clean root"
tar -xf "$tarball" -C "$root"
in_root() { chroot "$root" "$@"; }
# Everything but the kernel's, the runtime's and dpkg's own bookkeeping.
snapshot() {
  (cd "$root" && find . -xdev \( -path ./proc -o -path ./sys -o -path ./dev -o -path ./run -o -path ./tmp \
    -o -path ./var/lib/dpkg -o -path ./var/log -o -path ./var/cache \) -prune -o -printf '%p\n' | sort)
}
# added BEFORE AFTER ALLOWED_REGEX: fails when AFTER has a path that BEFORE has not and ALLOWED_REGEX does not match,
# or BEFORE one that AFTER lost.
added() {
  local extra lost
  extra="$(comm -13 "$1" "$2" | grep -Ev "$3" || true)"
  lost="$(comm -23 "$1" "$2")"
  [ -z "$lost" ] || fail "$4 lost files of the clean root: $lost"
  [ -z "$extra" ] || fail "$4 left: $extra"
}
snapshot >"$work/before"
cp "$main_deb" "$lab_deb" "$root/tmp/"

step "dpkg -i $(basename "$main_deb") $(basename "$lab_deb")"
in_root dpkg -i "/tmp/$(basename "$main_deb")" "/tmp/$(basename "$lab_deb")" >"$work/dpkg.log" 2>&1 ||
  { cat "$work/dpkg.log" >&2; fail "installation failed"; }
uid="$(in_root id -u legcal)" || fail "no user legcal"
[ "$uid" -lt 1000 ] || fail "legcal is not a system user (uid $uid)"
[ "$(stat -c '%u %a' "$root/var/lib/legcal")" = "$uid 750" ] || fail "/var/lib/legcal is not the service's, 0750"
for p in legcal legcald legcal-lab legcal-hub-sim legcal-hub-linux; do
  got="$(in_root "/usr/bin/$p" --version)" || fail "$p --version failed"
  [ "$got" = "$p $version" ] || fail "$p --version printed '$got', the package is $version"
done
in_root setpriv --reuid=legcal --regid=legcal --init-groups /usr/bin/legcald --config /etc/legcal/legcald.conf \
  --check-config >/dev/null || fail "legcald --check-config failed on the installed configuration"
completion="$(in_root bash -c 'source /usr/share/bash-completion/completions/legcal
  COMP_WORDS=(legcal calib); COMP_CWORD=1; _legcal; echo "${COMPREPLY[*]}"')"
[ "$completion" = calibrate ] || fail "bash completion of 'legcal calib' gave '$completion'"

step "legcald as user legcal with the installed configuration; legcal devices over /run/legcal/legcald.sock"
# systemd's RuntimeDirectory=legcal legcal/sim and STATE_DIRECTORY, by hand.
install -d -o "$uid" -g "$(in_root id -g legcal)" -m 0750 "$root/run/legcal" "$root/run/legcal/sim"
chroot --userspec=legcal:legcal "$root" env STATE_DIRECTORY=/var/lib/legcal /usr/bin/legcald \
  --config /etc/legcal/legcald.conf >"$work/legcald.log" 2>&1 &
daemon_pid=$!
for _ in $(seq 50); do [ -S "$root/run/legcal/legcald.sock" ] && break; sleep 0.1; done
in_root setpriv --reuid=legcal --regid=legcal --init-groups /usr/bin/legcal devices --json >"$work/devices.json" ||
  { cat "$work/legcald.log" >&2; fail "legcal devices could not reach the installed legcald"; }
grep -q '"devices"' "$work/devices.json" || fail "legcal devices answered: $(cat "$work/devices.json")"
kill "$daemon_pid"
wait "$daemon_pid" || fail "legcald did not stop cleanly on SIGTERM: $(cat "$work/legcald.log")"
daemon_pid=""
rm -rf "$root/run/legcal"

step "dpkg -r legcal legcal-lab"
in_root dpkg -r legcal legcal-lab >"$work/dpkg.log" 2>&1 || { cat "$work/dpkg.log" >&2; fail "removal failed"; }
snapshot >"$work/removed"
# adduser's backups of the shadow files; the state directory; the conffile; deb-systemd-helper's record of the
# unit's enablement and its removal mask (so a reinstall keeps the administrator's choice).
kept='^\./etc/(g?shadow-|legcal|legcal/legcald\.conf|systemd/system/legcald\.service|systemd/system/multi-user\.target\.wants/legcald\.service)$|^\./var/lib/legcal$|^\./var/lib/systemd/deb-systemd-helper-(enabled|masked)(/.*legcald\.service.*)?$'
added "$work/before" "$work/removed" "$kept" "removal"
grep -qx './var/lib/legcal' "$work/removed" || fail "removal took the state directory"

step "dpkg -P legcal legcal-lab"
in_root dpkg -P legcal legcal-lab >"$work/dpkg.log" 2>&1 || { cat "$work/dpkg.log" >&2; fail "purge failed"; }
snapshot >"$work/purged"
added "$work/before" "$work/purged" '^\./etc/g?shadow-$' "purge"
step "all package checks passed"

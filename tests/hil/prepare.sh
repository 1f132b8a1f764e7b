#!/usr/bin/env bash
# Fetches Debian's current amd64 kernel (downloaded and unpacked, never installed) and builds the HIL guest's
# initramfs; prints the directory holding `vmlinux` and `initramfs.cpio`.
#
# Cache: CACHE_DIR/<kernel package>_<version>/ holds the .deb, the uncompressed vmlinux and the initramfs. The
# initramfs is rebuilt when this script, init or hil-exit.c change (their hash is its key); a run with nothing
# changed costs only the apt-cache look-up. Without a package index (offline), the newest cached kernel is used.
set -euo pipefail

usage() {
  echo "usage: tests/hil/prepare.sh CACHE_DIR   (prints the directory with vmlinux and initramfs.cpio)" >&2
  exit 2
}
[ $# -eq 1 ] || usage
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
CACHE="$1"
mkdir -p "$CACHE"
CACHE="$(cd "$CACHE" && pwd)"

die() {
  echo "tests/hil/prepare.sh: $*" >&2
  exit 1
}
log() { echo "[hil] $*" >&2; }

for tool in apt-cache apt-get dpkg-deb xz depmod modprobe gcc busybox flock; do
  command -v "$tool" >/dev/null || die "needs '$tool' (tools/run test installs the HIL packages)"
done
BUSYBOX="$(command -v busybox)"
# busybox-static is a static binary; the dynamic busybox package would need its libraries in the guest.
if ldd "$BUSYBOX" >/dev/null 2>&1; then
  die "$BUSYBOX is dynamically linked: install busybox-static"
fi
IP="$(command -v ip || true)"
[ -n "$IP" ] || die "needs iproute2's ip"

# Modules the guest loads (dependencies are added from modules.dep): 9p root share, CAN (vcan, the SJA1000s of
# QEMU's kvaser_pci), uhid, and the USB gadget path (dummy_hcd, libcomposite's f_hid, usbhid on the host side).
MODULES=(virtio_pci 9p 9pnet_virtio vcan can can-raw can-dev sja1000 kvaser_pci uhid hid-generic usbhid dummy_hcd
         libcomposite usb_f_hid)

exec 9>"$CACHE/.lock"
flock 9

# 1. Resolve and fetch the kernel package. apt-cache takes seconds here, so its answer is kept for 6 hours
#    (resolved.txt; LEGCAL_HIL_REFRESH=1 asks again at once).
pkg=""
ver=""
if [ -z "${LEGCAL_HIL_REFRESH:-}" ] && [ -n "$(find "$CACHE/resolved.txt" -mmin -360 2>/dev/null)" ]; then
  read -r pkg ver <"$CACHE/resolved.txt" || true
fi
if [ -z "$pkg" ] || [ ! -f "$CACHE/${pkg}_${ver}/vmlinux" ]; then
  pkg="$(apt-cache depends linux-image-amd64 2>/dev/null |
         sed -n 's/.*Depends: \(linux-image-[0-9].*-amd64\)$/\1/p' | head -n1 || true)"
  if [ -n "$pkg" ]; then
    ver="$(apt-cache policy "$pkg" 2>/dev/null | sed -n 's/^ *Candidate: *//p' | head -n1)"
    [ -n "$ver" ] && [ "$ver" != "(none)" ] || die "apt knows $pkg but has no candidate version (run apt-get update)"
  fi
fi
kdir=""
if [ -n "$pkg" ]; then
  kdir="$CACHE/${pkg}_${ver}"
  if [ ! -f "$kdir/vmlinux" ]; then
    log "downloading $pkg $ver"
    rm -rf "$kdir.tmp"
    mkdir -p "$kdir.tmp"
    # apt-get download needs no root; as root it warns that the _apt sandbox cannot write here (harmless).
    (cd "$kdir.tmp" && apt-get download "$pkg=$ver" 2>&1 | { grep -v "unsandboxed as root" >&2 || true; }) ||
      die "apt-get download $pkg=$ver failed (a stale package index? run apt-get update)"
    deb="$(ls "$kdir.tmp"/*.deb)"
    mkdir -p "$kdir.tmp/x"
    dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$kdir.tmp/x" ./boot
    vmlinuz="$(ls "$kdir.tmp"/x/boot/vmlinuz-*)"
    # The bzImage wraps an xz-compressed ELF; QEMU boots the ELF directly (PVH entry), about 3x faster.
    off="$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$vmlinuz" | head -n1 | cut -d: -f1 || true)"
    [ -n "$off" ] || die "no xz stream in $vmlinuz (the kernel is compressed another way?)"
    tail -c +"$((off + 1))" "$vmlinuz" | xz -dcq >"$kdir.tmp/vmlinux" 2>/dev/null || true  # trailing data is fine
    [ "$(head -c 4 "$kdir.tmp/vmlinux" | od -An -c | tr -d ' ')" = "177ELF" ] ||
      die "the payload of $vmlinuz is not an ELF kernel"
    mv "$deb" "$kdir.tmp/kernel.deb"
    rm -rf "$kdir.tmp/x" "$kdir"
    mv "$kdir.tmp" "$kdir"
    # Older kernels of this cache are of no further use.
    find "$CACHE" -mindepth 1 -maxdepth 1 -type d -name 'linux-image-*' ! -path "$kdir" -exec rm -rf {} +
  fi
  [ -f "$CACHE/resolved.txt" ] && [ "$(cat "$CACHE/resolved.txt")" = "$pkg $ver" ] || echo "$pkg $ver" >"$CACHE/resolved.txt"
else
  kdir="$(ls -d "$CACHE"/linux-image-*/ 2>/dev/null | sort -V | tail -n1 || true)"
  kdir="${kdir%/}"
  [ -n "$kdir" ] && [ -f "$kdir/vmlinux" ] ||
    die "apt-cache cannot resolve linux-image-amd64 (no package index: run apt-get update) and nothing is cached"
  log "no package index: using the cached $(basename "$kdir")"
fi

# 2. The initramfs, keyed by what goes into it.
key="$(cat "${BASH_SOURCE[0]}" "$HERE/init" "$HERE/hil-exit.c" "$BUSYBOX" "$IP" | sha256sum | cut -c1-16)"
if [ -f "$kdir/initramfs.cpio" ] && [ "$(cat "$kdir/initramfs.key" 2>/dev/null)" = "$key" ]; then
  echo "$kdir"
  exit 0
fi
log "building the initramfs for $(basename "$kdir")"
work="$kdir/initramfs.tmp"
rm -rf "$work"
mkdir -p "$work/x" "$work/root"/{bin,sbin,dev,proc,sys,tmp,host,lib/modules}
dpkg-deb --fsys-tarfile "$kdir/kernel.deb" | tar -x -C "$work/x" ./lib/modules
kver="$(ls "$work/x/lib/modules")"
[ "$(echo "$kver" | wc -l)" -eq 1 ] || die "expected one module tree in the kernel package, found: $kver"
depmod -b "$work/x" "$kver"
root="$work/root"
mdir="$root/lib/modules/$kver"
mkdir -p "$mdir"
for f in modules.builtin modules.builtin.modinfo modules.order; do
  cp "$work/x/lib/modules/$kver/$f" "$mdir/"
done
for m in "${MODULES[@]}"; do
  deps="$(modprobe -d "$work/x" -S "$kver" --show-depends "$m" 2>&1)" || die "module $m: $deps"
  # Lines are "insmod /path/x.ko [params]" or "builtin x"; copy every file, keeping the tree's layout.
  while read -r kind path _; do
    [ "$kind" = insmod ] || continue
    rel="${path#"$work/x"}"
    mkdir -p "$root$(dirname "$rel")"
    cp -n "$path" "$root$rel"
  done <<<"$deps"
done
depmod -b "$root" "$kver"

cp "$BUSYBOX" "$root/bin/busybox"
for applet in $("$root/bin/busybox" --list); do
  # Skip the applet named busybox (a link onto itself would replace the binary) and the ones we bring ourselves.
  case "$applet" in busybox | ip) continue ;; esac
  [ -e "$root/bin/$applet" ] || ln -s busybox "$root/bin/$applet"
done
ln -sf ../bin/busybox "$root/sbin/modprobe"
# iproute2's ip (busybox ip cannot set "type can bitrate ..."), with the libraries ldd lists.
cp "$IP" "$root/bin/ip"
{ ldd "$IP" || true; } | grep -o '/[^ ]*' | while read -r lib; do
  mkdir -p "$root$(dirname "$lib")"
  cp -L "$lib" "$root$lib"
done
gcc -static -Os -o "$root/bin/hil-exit" "$HERE/hil-exit.c"
install -m 0755 "$HERE/init" "$root/init"

(cd "$root" && find . | LC_ALL=C sort | "$root/bin/busybox" cpio -o -H newc -R 0:0 2>/dev/null) >"$work/initramfs.cpio"
mv "$work/initramfs.cpio" "$kdir/initramfs.cpio"
echo "$key" >"$kdir/initramfs.key"
rm -rf "$work"
log "initramfs: $(du -h "$kdir/initramfs.cpio" | cut -f1), kernel $kver"
echo "$kdir"

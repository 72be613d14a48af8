# Sourced by the scripts that build or test in a Debian root (scripts/ci/test-debian.sh,
# scripts/ci/test-portable.sh, scripts/build/release.sh):
#   ensure_root ROOT SUITE "PACKAGES"
# makes ROOT with `debootstrap --variant=minbase SUITE` plus PACKAGES (no recommends), or
# keeps the one there when it was made with the same package list (ROOT/.facekeep-packages).
# A root is built in ROOT.new and moved into place only when complete. Prints what it does;
# returns non-zero with a message when something fails. Needs root and Debian's archive
# (FACEKEEP_DEBIAN_MIRROR, default deb.debian.org).
ensure_root() {
  local root=$1 suite=$2 packages
  packages=$(echo $3)  # one line
  if [ -f "$root/.facekeep-packages" ] && [ "$(cat "$root/.facekeep-packages")" = "$packages" ]; then
    echo "== $suite root: cached in $root"
    return 0
  fi
  local mirror=${FACEKEEP_DEBIAN_MIRROR:-http://deb.debian.org/debian} new="$root.new" t0
  t0=$(date +%s)
  echo "== $suite root: building $root (debootstrap, then: $packages)"
  command -v debootstrap >/dev/null || PATH=$PATH:/usr/sbin:/sbin
  command -v debootstrap >/dev/null || DEBIAN_FRONTEND=noninteractive apt-get install -y -q debootstrap >/dev/null \
    || { echo "ensure_root: debootstrap is missing and could not be installed" >&2; return 1; }
  rm -rf --one-file-system "$new"
  debootstrap --variant=minbase "$suite" "$new" "$mirror" >/dev/null \
    || { echo "ensure_root: debootstrap $suite failed" >&2; return 1; }
  cp /etc/resolv.conf "$new/etc/resolv.conf"
  # a mirror snapshot of unstable may be older than its Release file's Valid-Until
  echo 'Acquire::Check-Valid-Until "false";' > "$new/etc/apt/apt.conf.d/99facekeep"
  mount -t proc proc "$new/proc" || { echo "ensure_root: cannot mount proc in $new" >&2; return 1; }
  chroot "$new" /bin/sh -c "apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
      --no-install-recommends $packages >/dev/null && apt-get clean"
  local rc=$?
  umount -l "$new/proc"
  [ $rc -eq 0 ] || { echo "ensure_root: apt-get in the $suite root failed" >&2; return 1; }
  echo "$packages" > "$new/.facekeep-packages"
  if [ -d "$root" ]; then
    if findmnt -rn -o TARGET | grep -q "^$root/"; then
      echo "ensure_root: $root still has mounts; not replacing it" >&2
      return 1
    fi
    rm -rf --one-file-system "$root"
  fi
  mv "$new" "$root"
  echo "$suite root ready in $(( $(date +%s) - t0 )) s"
}

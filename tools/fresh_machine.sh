#!/usr/bin/env bash
# Run the project's commands on a new Debian 12 machine: a debootstrap'd bookworm root entered with
# chroot, nothing in it but what Debian's minbase, python3, python3-venv, git and ca-certificates bring.
#
#   sudo tools/fresh_machine.sh [options] [-- COMMAND ...]
#
# A new machine hides nothing that a machine set up by hand would: every package the project needs
# must come from run.sh. Run this before landing any change to run.sh, requirements.txt, tools/,
# build_fmu.py or a new system dependency (docs/development.md, "A new machine").
#
# What it does:
#   1. base tree (cached): debootstrap --variant=minbase --include=python3,python3-venv,git,
#      ca-certificates bookworm, made once into $CACHE/base (a stamp file marks it complete);
#   2. a fresh copy of it per run in $CACHE/runs/<stamp>/root (the base is never touched);
#   3. this machine's /etc/resolv.conf, CA bundle, /etc/pip.conf and apt sources copied in, the
#      PIP_* environment passed on; /proc, /sys, /dev, /dev/pts, /dev/shm (tmpfs) mounted;
#   4. the project cloned into /root/StewartPneumatic at REF (committed work only: commit first);
#   5. COMMAND run there (default: ./run.sh demo, then ./run.sh test), each command timed;
#   6. on exit, whatever still runs inside the root (wineserver, say) is killed, the mounts are
#      undone, and the copy removed unless --keep.
# Output: $CACHE/runs/<stamp>/log (everything the commands printed), summary.txt (per command: exit
# status and wall time; the Debian packages run.sh installed beyond the base; the Python used).
# Exit status: that of the first command that failed, else 0.
#
# Options:
#   --repo DIR      the repository to clone (default: the one this script is in)
#   --ref REF       the commit to check out (default: HEAD of --repo)
#   --cache DIR     where the base tree and the runs live (default: $SP_FRESH_CACHE or
#                   /var/cache/stewartpneumatic-fresh-machine; never inside the repository)
#   --keep          keep the run's root for inspection (its mounts are undone all the same)
#   --rebuild-base  make the base tree anew
#   --env NAME=VAL  set NAME in the commands' environment (repeatable; e.g. --env CI=true)
set -euo pipefail

SELF_DIR=$(cd "$(dirname "$0")" && pwd)
REPO=$(cd "$SELF_DIR/.." && pwd)
REF=HEAD
CACHE=${SP_FRESH_CACHE:-/var/cache/stewartpneumatic-fresh-machine}
KEEP=0
REBUILD=0
EXTRA_ENV=()
SUITE=bookworm
MIRROR=http://deb.debian.org/debian
INCLUDE=python3,python3-venv,git,ca-certificates
COMMANDS=()

while [ $# -gt 0 ]; do
  case "$1" in
    --repo) REPO=$(cd "$2" && pwd); shift 2 ;;
    --ref) REF=$2; shift 2 ;;
    --cache) CACHE=$2; shift 2 ;;
    --keep) KEEP=1; shift ;;
    --rebuild-base) REBUILD=1; shift ;;
    --env) EXTRA_ENV+=("$2"); shift 2 ;;
    --) shift; COMMANDS=("$@"); break ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "fresh_machine: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
[ ${#COMMANDS[@]} -gt 0 ] || COMMANDS=("./run.sh demo" "./run.sh test")

[ "$(id -u)" = 0 ] || { echo "fresh_machine: must run as root (debootstrap, mount, chroot)" >&2; exit 2; }
case "$CACHE" in "$REPO"|"$REPO"/*) echo "fresh_machine: --cache must be outside the repository" >&2; exit 2 ;; esac
COMMIT=$(git -C "$REPO" rev-parse --verify "$REF^{commit}")

if ! command -v debootstrap >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends debootstrap >/dev/null
fi

BASE=$CACHE/base
mkdir -p "$CACHE/runs"
exec 9>"$CACHE/.lock"
flock 9   # one base build at a time; runs may then go on side by side
if [ $REBUILD = 1 ] || [ ! -f "$CACHE/base.stamp" ]; then
  rm -rf "$BASE" "$CACHE/base.stamp"
  echo "fresh_machine: debootstrap --variant=minbase --include=$INCLUDE $SUITE (once, into $BASE)"
  t0=$(date +%s)
  debootstrap --variant=minbase --include="$INCLUDE" "$SUITE" "$BASE" "$MIRROR" > "$CACHE/debootstrap.log" 2>&1 \
    || { echo "fresh_machine: debootstrap failed, see $CACHE/debootstrap.log" >&2; exit 1; }
  chroot "$BASE" apt-get clean
  echo "$SUITE $INCLUDE $(date -u +%FT%TZ) $(( $(date +%s) - t0 )) s" > "$CACHE/base.stamp"
fi
flock -u 9

RUN=$CACHE/runs/$(date -u +%Y%m%dT%H%M%SZ)-${COMMIT:0:8}-$$
R=$RUN/root
LOG=$RUN/log
SUMMARY=$RUN/summary.txt
mkdir -p "$RUN"
MOUNTS=()

cleanup() {
  local rc=$? pid root m i
  set +e
  # processes still running inside the root (wineserver, a hung test) would keep the mounts busy
  for pid in $(ls /proc | grep -E '^[0-9]+$'); do
    root=$(readlink "/proc/$pid/root" 2>/dev/null) || continue
    case "$root" in "$R"|"$R"/*) kill -9 "$pid" 2>/dev/null ;; esac
  done
  sleep 0.5
  for (( i=${#MOUNTS[@]}-1; i>=0; i-- )); do
    m=${MOUNTS[i]}
    umount "$m" 2>/dev/null || umount -l "$m" 2>/dev/null || echo "fresh_machine: could not unmount $m" >&2
  done
  if [ $KEEP = 0 ] && ! grep -qs " $R" /proc/mounts; then
    rm -rf "$R"
  fi
  echo "fresh_machine: log $LOG; summary $SUMMARY"
  [ $KEEP = 1 ] && echo "fresh_machine: root kept at $R"
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

echo "fresh_machine: copying the base tree to $R"
cp -a "$BASE" "$R"

# the network set-up and package registry configuration of this machine, nothing else of it
cp /etc/resolv.conf "$R/etc/resolv.conf"
[ -f /etc/ssl/certs/ca-certificates.crt ] && cp /etc/ssl/certs/ca-certificates.crt "$R/etc/ssl/certs/ca-certificates.crt"
[ -f /etc/pip.conf ] && cp /etc/pip.conf "$R/etc/pip.conf"
# Debian's sources as this machine has them (bookworm, -updates, -security), deb lines only: a new
# machine has no deb-src line, run.sh must add it
rm -f "$R/etc/apt/sources.list"
for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.sources /etc/apt/sources.list.d/*.list; do
  [ -f "$f" ] || continue
  if grep -q 'deb\.debian\.org\|security\.debian\.org' "$f" && ! grep -q '^Types: *deb-src\|^deb-src' "$f"; then
    cp "$f" "$R/etc/apt/${f#/etc/apt/}"
  fi
done
[ -n "$(ls "$R/etc/apt/sources.list.d/" 2>/dev/null)" ] || [ -f "$R/etc/apt/sources.list" ] \
  || echo "deb $MIRROR $SUITE main" > "$R/etc/apt/sources.list"

mnt() { mount "$@"; MOUNTS+=("${@: -1}"); }
mnt -t proc proc "$R/proc"
mnt -t sysfs sysfs "$R/sys"
mnt --bind /dev "$R/dev"
mnt --bind /dev/pts "$R/dev/pts"
mnt -t tmpfs -o mode=1777 tmpfs "$R/dev/shm"

git clone -q --no-hardlinks "$REPO" "$R/root/StewartPneumatic"
git -C "$R/root/StewartPneumatic" checkout -q "$COMMIT"

chroot "$R" dpkg-query -W -f '${Package}\n' | sort > "$RUN/packages.before"

ENVV=(HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 TERM=dumb)
while IFS= read -r v; do ENVV+=("$v"); done < <(env | grep '^PIP_' || true)
ENVV+=("${EXTRA_ENV[@]}")

{
  echo "commit  $COMMIT"
  echo "base    $(cat "$CACHE/base.stamp")"
  echo "python  $(chroot "$R" python3 --version 2>&1)"
  echo "env     ${EXTRA_ENV[*]:-(none beyond HOME PATH LANG TERM PIP_*)}"
} > "$SUMMARY"
cat "$SUMMARY"

status=0
for c in "${COMMANDS[@]}"; do
  echo "fresh_machine: \$ $c" | tee -a "$LOG"
  t0=$(date +%s)
  set +e
  chroot "$R" /usr/bin/env -i "${ENVV[@]}" /bin/bash -c "cd /root/StewartPneumatic && $c" < /dev/null 2>&1 | tee -a "$LOG"
  rc=${PIPESTATUS[0]}
  set -e
  dt=$(( $(date +%s) - t0 ))
  printf 'command %-20s exit %d  %d s (%dm%02ds)\n' "$c" "$rc" "$dt" $((dt / 60)) $((dt % 60)) | tee -a "$SUMMARY"
  if [ "$rc" != 0 ]; then status=$rc; break; fi
done

chroot "$R" dpkg-query -W -f '${Package}\n' | sort > "$RUN/packages.after"
comm -13 "$RUN/packages.before" "$RUN/packages.after" > "$RUN/packages.installed"
echo "packages installed beyond the base: $(wc -l < "$RUN/packages.installed")" >> "$SUMMARY"
echo "  requested by run.sh: $(grep -h 'run.sh: installing' "$LOG" | sed 's/.*installing: //' | tr '\n' ' ')" >> "$SUMMARY"
tail -n 2 "$SUMMARY"
exit $status

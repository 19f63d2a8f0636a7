#!/usr/bin/env bash
# FreeCAD 1.0 (Debian 13's freecad 1.0.0, Python 3.13, numpy 2) in a chroot, for the workbench tests.
#
#   bash tools/freecad1.sh build          build the chroot once (about 3.5 min, 2 GB), reuse it after
#   bash tools/freecad1.sh test OUTDIR    run the add-on's FreeCAD tests inside it: `freecadcmd -t TestRreo`,
#                                         `freecad -t TestRreoGui` and the GUI script under Xvfb; reports
#                                         and screenshot in OUTDIR
#
# Root only (debootstrap, chroot).  Every mount is made inside a private mount namespace
# (unshare -m --propagation private), so nothing is left mounted and nothing leaks into the host.
# FreeCAD 1.0's Python ignores PYTHONPATH: the checkout is installed as a user Mod
# ($HOME/.local/share/FreeCAD/Mod/rreo -> the checkout, bind-mounted at /rreo), Debian's
# python3-ezdxf serves the DXF export (there is no numpy<2 wheel for Python 3.13).
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$(pwd)"
ROOT="${RREO_FREECAD1_ROOT:-/var/cache/rreo/freecad1-trixie}"
MIRROR="${RREO_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
PACKAGES="freecad python3-numpy python3-scipy python3-ezdxf python3-matplotlib xvfb xauth"

build() {
    if [ -x "$ROOT/usr/bin/freecadcmd" ]; then
        return 0
    fi
    if ! command -v debootstrap >/dev/null; then
        apt-get update -q >&2
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends debootstrap >&2
    fi
    mkdir -p "$(dirname "$ROOT")"
    rm -rf "$ROOT.tmp"
    echo "freecad1: debootstrap trixie into $ROOT" >&2
    debootstrap --variant=minbase trixie "$ROOT.tmp" "$MIRROR" >&2
    cp /etc/resolv.conf "$ROOT.tmp/etc/resolv.conf"
    unshare -m --propagation private sh -c "
        mount -t proc proc '$ROOT.tmp/proc' && mount --rbind /dev '$ROOT.tmp/dev' &&
        chroot '$ROOT.tmp' sh -c 'apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
            --no-install-recommends $PACKAGES && apt-get clean'" >&2
    mv "$ROOT.tmp" "$ROOT"  # only a complete chroot gets the final name
}

run_tests() {
    local out="$1"
    mkdir -p "$out"
    out="$(cd "$out" && pwd)"
    [ -x "$ROOT/usr/bin/freecadcmd" ] || { echo "freecad1: no chroot at $ROOT: run 'bash tools/freecad1.sh build'" >&2; exit 2; }
    # inside: /rreo is the checkout, /out the report folder, HOME a fresh folder with the Mod link
    unshare -m --propagation private sh -c "
        set -e
        mount -t proc proc '$ROOT/proc'
        mount --rbind /dev '$ROOT/dev'
        mkdir -p '$ROOT/rreo' '$ROOT/out' '$ROOT/tmp'
        mount --bind '$REPO' '$ROOT/rreo'
        mount --bind '$out' '$ROOT/out'
        mount -t tmpfs tmpfs '$ROOT/tmp'
        chroot '$ROOT' env -i PATH=/usr/bin:/bin HOME=/tmp/home LANG=C.UTF-8 QTWEBENGINE_DISABLE_SANDBOX=1 \
            sh -c '
                mkdir -p /tmp/home/.local/share/FreeCAD/Mod
                ln -s /rreo /tmp/home/.local/share/FreeCAD/Mod/rreo
                cd /tmp
                freecadcmd -t TestRreo > /out/headless.txt 2>&1; echo \$? > /out/headless.rc
                timeout 300 xvfb-run -a -s \"-screen 0 1600x1000x24\" freecad -t TestRreoGui \
                    > /out/guitests.txt 2>&1; echo \$? > /out/guitests.rc
                RREO_FC_RESULT=/out/gui.json RREO_FC_SHOT=/out/screenshot.png timeout 300 \
                    xvfb-run -a -s \"-screen 0 1600x1000x24\" freecad /rreo/tests/freecad/gui_script.py \
                    > /out/gui.txt 2>&1; echo \$? > /out/gui.rc
                freecadcmd --version > /out/version.txt 2>&1 || true
            '
    "
}

case "${1:-}" in
    build) build ;;
    test) run_tests "${2:?give the report folder}" ;;
    *) echo "usage: bash tools/freecad1.sh build | test OUTDIR" >&2; exit 2 ;;
esac

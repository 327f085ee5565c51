#!/usr/bin/env bash
# warp-lang for the GPU host, whose image lacks it, past the device tool's 64 MiB limit on what travels: its wheel is
# 150 MB, the repository's files and .whl already 45 MB of a call. Here the wheel is unpacked without its examples
# and packed again with xz (about 100 MB), then cut into pieces that ride along on calls to one warm machine (its
# copy of the repository keeps ignored files between calls, so .whl need travel only with the first); there each
# call stashes what came in /tmp/warp, and the last one joins, checks and unpacks them into /tmp/site.
#   here:  bash bench/warp_wheel.sh pieces [WHEEL...]   # downloads warp-lang==$WARP_VERSION (default 1.20.0, what
#          #   mujoco-mjx[warp] pins) unless given wheels (several: one archive, e.g. numba and llvmlite for the CPU
#          #   MuJoCo peer, with WARP_PIECES=.peer WARP_STASH=/tmp/peer on both sides); writes .warp/NAME.tar.xz.part-KK
#          #   and .warp/NAME.sha256 and prints a carry list per call (~3 minutes of xz on 2 cores)
#   there: bash bench/warp_wheel.sh stash            # first in every call that carries pieces: copies them to /tmp/warp
#   there: bash bench/warp_wheel.sh join             # prints the joined archive's path once every piece has come and
#          #   its SHA-256 matches; else says which pieces are missing, exit 1
#   there: bash bench/warp_wheel.sh install          # join, then unpack it into /tmp/site (the call prefix's target)
# env WARP_PIECE_BYTES (default 50000000: two pieces, one a call beside the repository, after a first call that brings
# .whl; run so on an H100 on 2026-12-25, bench/results/h100-warp-backend/),
# WARP_PIECES (default .warp, ignored by git), WARP_STASH (default /tmp/warp), WARP_SITE (default /tmp/site)
set -euo pipefail
cd "$(dirname "$0")/.."
version=${WARP_VERSION:-1.20.0}
piece_bytes=${WARP_PIECE_BYTES:-50000000}
pieces_dir=${WARP_PIECES:-.warp}
stash_dir=${WARP_STASH:-/tmp/warp}
site=${WARP_SITE:-/tmp/site}
limit=$((64 * 1024 * 1024))
die() { echo "warp_wheel.sh: $*" >&2; exit 1; }

pieces() {
    mkdir -p "$pieces_dir"
    case "$pieces_dir" in  # a folder of the repository stays out of git (untracked files would travel on every call)
        /* | */*) ;;
        *) if [ -d .git ]; then grep -qx "/$pieces_dir/" .git/info/exclude 2>/dev/null || echo "/$pieces_dir/" >> .git/info/exclude; fi ;;
    esac
    rm -f "$pieces_dir"/*
    local wheel wheels name count unpacked
    if [ $# -ge 1 ]; then
        for wheel in "$@"; do [ -f "$wheel" ] || die "no wheel at $wheel"; done
        wheels=("$@")
    else
        python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
            --platform manylinux_2_28_x86_64 --platform manylinux2014_x86_64 -d "$pieces_dir" "warp-lang==$version"
        wheels=("$(ls "$pieces_dir"/*.whl)")
    fi
    name=$(basename "${wheels[0]}" .whl)
    [ ${#wheels[@]} -eq 1 ] || name="$name+$((${#wheels[@]} - 1))"  # several wheels: one archive, named for the first
    unpacked=$(mktemp -d)
    for wheel in "${wheels[@]}"; do python3 -m zipfile -e "$wheel" "$unpacked"; done
    rm -rf "$unpacked"/*/examples  # warp/examples: demos and assets (5 MB) that MJX never imports
    tar -C "$unpacked" -cf - . | xz -9 -T0 > "$pieces_dir/$name.tar.xz"
    rm -rf "$unpacked"
    [ $# -ge 1 ] || rm "${wheels[0]}"  # the download
    split -b "$piece_bytes" -d -a 2 "$pieces_dir/$name.tar.xz" "$pieces_dir/$name.tar.xz.part-"
    count=$(ls "$pieces_dir/$name".tar.xz.part-* | wc -l)
    echo "$(sha256sum "$pieces_dir/$name.tar.xz" | cut -d' ' -f1) $count" > "$pieces_dir/$name.sha256"
    rm "$pieces_dir/$name.tar.xz"
    # each call's carry: the first beside .whl, the later ones without it, as many pieces as fit what travels anyway
    local used carry='".whl"' part size call=1 tree whl
    tree=$( (git ls-files -z; git ls-files -z -o --exclude-standard) 2>/dev/null | xargs -0 -r stat -c %s | awk '{s += $1} END {print s + 0}')
    whl=$( [ -d .whl ] && du -sb .whl | cut -f1 || echo 0)
    used=$((tree + whl))
    for part in "$pieces_dir/$name".sha256 "$pieces_dir/$name".tar.xz.part-*; do
        size=$(stat -c %s "$part")
        if [ $((used + size)) -gt "$limit" ]; then
            echo "call $call carry: [$carry]"
            call=$((call + 1)); used=$tree; carry=""
        fi
        used=$((used + size)); carry="${carry:+$carry, }\"$part\""
    done
    echo "call $call carry: [$carry]"
    echo "each call: bash bench/warp_wheel.sh stash; the last: bash bench/warp_wheel.sh install"
}

stash() {
    mkdir -p "$stash_dir"
    if ls "$pieces_dir"/* > /dev/null 2>&1; then cp -n "$pieces_dir"/* "$stash_dir"/; fi
    echo "$stash_dir holds $(ls "$stash_dir" | grep -c 'part-' || true) pieces"
}

join() {
    local sums name sha count missing="" k
    stash > /dev/null
    sums=$(ls "$stash_dir"/*.sha256 2>/dev/null | head -1)
    [ -n "$sums" ] || die "no NAME.sha256 in $stash_dir: carry the first call's list (bash bench/warp_wheel.sh pieces prints it)"
    name=$(basename "$sums" .sha256)
    read -r sha count < "$sums"
    for ((k = 0; k < count; k++)); do
        [ -f "$(printf '%s/%s.tar.xz.part-%02d' "$stash_dir" "$name" "$k")" ] || missing="$missing $k"
    done
    [ -z "$missing" ] || die "pieces missing:$missing of $count (carry them; a machine that was given back keeps none)"
    cat "$stash_dir/$name".tar.xz.part-* > "$stash_dir/$name.tar.xz"
    [ "$(sha256sum "$stash_dir/$name.tar.xz" | cut -d' ' -f1)" = "$sha" ] || die "the joined $stash_dir/$name.tar.xz fails its SHA-256"
    echo "$stash_dir/$name.tar.xz"
}

case "${1:-}" in
    pieces) shift; pieces "$@" ;;
    stash) stash ;;
    join) join ;;
    install) archive=$(join) && mkdir -p "$site" && tar -C "$site" -xJf "$archive" \
        && echo "unpacked $(basename "$archive") into $site" ;;
    *) die "usage: bash bench/warp_wheel.sh pieces [WHEEL...] | stash | join | install" ;;
esac

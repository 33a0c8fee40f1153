#!/bin/sh
# Makes the fuzz seeds that follow the shipped config: the config corpus's
# shipped.yaml, and the gait-library corpus's trained.txt (a valid library,
# trained by the current hexapod-train) and truncated.txt (the same file cut
# inside a model, so the loader refuses it for the cut, not for an older
# field). Run it after a change to config/hexapod.yaml or to the library's
# format; the corpus runs (ctest fuzz_corpus.*) fail while a seed meant to be
# valid is refused.
#
#   tests/fuzz/make_seeds.sh [BIN_DIR]     (default: tools/hexapod build --print-bin-dir)
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=${1:-$("$root/tools/hexapod" build --print-bin-dir)}
corpus="$root/tests/fuzz/corpus"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

cp "$root/config/hexapod.yaml" "$corpus/config/shipped.yaml"

# fuzz_gait_library.cpp checks libraries against the shipped config with
# elanfis.rules = 2 (kRules there), which keeps the seed small.
sed -E 's/^(  rules:) [0-9]+/\1 2/' "$root/config/hexapod.yaml" > "$tmp/config.yaml"
grep -Eq '^  rules: 2( |$)' "$tmp/config.yaml" || { echo "make_seeds.sh: no elanfis 'rules:' line to set" >&2; exit 1; }
"$bin/hexapod-train" --config "$tmp/config.yaml" --out "$tmp/trained.txt" > /dev/null
# The comment naming the config the library came from would name $tmp.
sed 's|^# Trained from .*|# Written by tests/fuzz/make_seeds.sh: hexapod-train, config/hexapod.yaml with elanfis.rules 2.|' \
  "$tmp/trained.txt" > "$corpus/gait_library/trained.txt"
size=$(wc -c < "$corpus/gait_library/trained.txt")
head -c $((size * 2 / 3)) "$corpus/gait_library/trained.txt" > "$corpus/gait_library/truncated.txt"
echo "wrote $corpus/config/shipped.yaml, $corpus/gait_library/trained.txt ($size bytes), truncated.txt"

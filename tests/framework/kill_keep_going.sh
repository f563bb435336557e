#!/usr/bin/env bash
# SIGKILL of `larmor run --keep-going` while a stage runs: the products of the stages that
# finished are in the run folder, and provenance.json says the run is partial, in progress, and
# names the stages not finished; a rerun then ends with status ok.
#   kill_keep_going.sh LARMOR PIPELINE PLUGIN_PATH WORK   (PIPELINE: sleeper.yaml)
set -uo pipefail
larmor=$1 pipeline=$2 plugins=$3 work=$4
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
rm -rf "$work" && mkdir -p "$work" || fail "cannot make $work"
folder=$work/run
"$larmor" run "$pipeline" --keep-going --plugin-path "$plugins" --out "$folder" \
  >/dev/null 2>"$work/err" &
pid=$!
# `good` finishes at once, `sleep` runs for 30 s: wait (at most 20 s) for good's product.
for ((i = 0; i < 200; ++i)); do
  [[ -f $folder/good.table.csv ]] && grep -qs '"good"' "$folder/provenance.json" && break
  sleep 0.1
done
kill -9 "$pid"
wait "$pid" 2>/dev/null
[[ -f $folder/good.table.csv ]] || fail "no good.table.csv: $(ls -a "$folder")"
provenance=$folder/provenance.json
grep -q '^  "status": "partial"' "$provenance" || fail "provenance.json is not partial"
grep -q '^  "in_progress": true' "$provenance" || fail "provenance.json is not in progress"
sed -n '/^  "not_finished": \[/,/^  \]/p' "$provenance" | grep -q '"sleep"' ||
  fail "provenance.json does not name 'sleep' as not finished"
sed -n '/^  "products": \[/,/^  \]/p' "$provenance" | grep -q '"good.table.csv"' ||
  fail "provenance.json does not list good.table.csv"
[[ ! -e $folder/sleep.table.csv ]] || fail "a product of the stage that did not finish"
"$larmor" run "$pipeline" --keep-going --plugin-path "$plugins" --out "$folder" \
  --set sleep.seconds=0 >/dev/null 2>"$work/err" || fail "the rerun failed: $(cat "$work/err")"
grep -q '^  "status": "ok"' "$provenance" || fail "the rerun's provenance.json is not ok"
grep -q '"in_progress"' "$provenance" && fail "the rerun's provenance.json is still in progress"
[[ -f $folder/after_sleep.copy.csv ]] || fail "the rerun wrote no after_sleep.copy.csv"
echo "killed while 'sleep' ran: good's product kept, provenance partial naming 'sleep'; rerun ok"

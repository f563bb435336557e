#!/usr/bin/env bash
# SIGKILL of `larmor run` at random points (seeded, the seed printed): after each kill the run
# folder holds either the complete products of a finished run, equal to a clean run's, with its
# provenance.json and larmor.log, or none of them; the user's own file in it survives; no
# .partial file is in it. The next point is a rerun into the same folder, and at the end a
# rerun runs to its end and gives a clean run's products. Prints how many points fell before
# the stages (the pipeline loading), during the stages, during the writing of the run folder,
# and after the run had ended.
#   kill_run.sh LARMOR PIPELINE WORK POINTS SEED [larmor run options...]
# KILL_FROM_PERCENT=90 draws the points from the last part of the run only (from 90% of the
# clean run's time), where the run folder is written.
set -uo pipefail
larmor=$1 pipeline=$2 work=$3 points=$4 seed=$5
shift 5
options=("$@")
folder=$work/run
clean=$work/clean
fail() {
  echo "FAIL (seed $seed, point $k): $*" >&2
  exit 1
}
k=0
rm -rf "$work" && mkdir -p "$work" || fail "cannot make $work"
echo "kill test: $points points, seed $seed"

# The products of a run folder with their SHA-256, one per line, sorted (not the run's own
# provenance.json and larmor.log, nor the user's notes.txt).
products_of() {
  (cd "$1" && find . -maxdepth 1 -type f ! -name provenance.json ! -name larmor.log \
    ! -name notes.txt -printf '%f\n' | LC_ALL=C sort | xargs -r sha256sum)
}
milliseconds() { echo $(($(date +%s%N) / 1000000)); }

begin=$(milliseconds)
"$larmor" run "$pipeline" --out "$clean" "${options[@]}" >/dev/null 2>"$work/clean.err" ||
  fail "the clean run failed: $(tail -3 "$work/clean.err")"
run_ms=$(($(milliseconds) - begin))
products_of "$clean" >"$work/clean.sha256"
count=$(wc -l <"$work/clean.sha256")
echo "clean run: $run_ms ms, $count products"

# The folder after a kill: the user's file, and either no product or exactly the clean run's,
# listed by an ok provenance.json.
check_folder() {
  [[ -f $folder/notes.txt ]] || fail "the user's notes.txt is gone"
  if compgen -G "$folder/.*.partial" >/dev/null; then fail "a .partial file: $(ls -a "$folder")"; fi
  products_of "$folder" >"$work/now.sha256"
  if [[ ! -s $work/now.sha256 ]]; then
    ! grep -qs '^  "status": "ok"' "$folder/provenance.json" ||
      fail "provenance.json says ok, but there is no product"
    return
  fi
  cmp -s "$work/now.sha256" "$work/clean.sha256" ||
    fail "the products differ from the clean run's: $(diff "$work/clean.sha256" "$work/now.sha256" | head -5)"
  grep -q '^  "status": "ok"' "$folder/provenance.json" || fail "provenance.json does not say ok"
  listed=$(sed -n '/^  "products": \[/,/^  \]/p' "$folder/provenance.json" | grep -c '^    "')
  [[ $listed == "$count" ]] || fail "provenance.json lists $listed products, not $count"
  [[ -s $folder/larmor.log ]] || fail "no larmor.log beside the products"
}

mkdir -p "$folder" && echo "the user's notes" >"$folder/notes.txt"
RANDOM=$seed
declare -A phases=([before]=0 [stages]=0 [writing]=0 [after]=0)
staging_pattern="$work/.run.larmor-staging-*"
for ((k = 1; k <= points; ++k)); do
  # Uniform over the clean run's time (from KILL_FROM_PERCENT of it) and 5% more.
  from_ms=$((run_ms * ${KILL_FROM_PERCENT:-0} / 100))
  delay_ms=$((from_ms + (RANDOM * 32768 + RANDOM) % (run_ms * 105 / 100 - from_ms + 1)))
  "$larmor" run "$pipeline" --out "$folder" "${options[@]}" >/dev/null 2>"$work/run.err" &
  pid=$!
  sleep "$(printf '%d.%03d' $((delay_ms / 1000)) $((delay_ms % 1000)))"
  if [[ $(cut -d' ' -f3 "/proc/$pid/stat" 2>/dev/null) == Z || ! -e /proc/$pid ]]; then
    phase=after
  elif compgen -G "$staging_pattern" >/dev/null; then
    phase=writing
  elif grep -q '^\[larmor\] info: running ' "$work/run.err"; then
    phase=stages
  else
    phase=before
  fi
  kill -9 "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  phases[$phase]=$((phases[$phase] + 1))
  check_folder
done
k=final
"$larmor" run "$pipeline" --out "$folder" "${options[@]}" >/dev/null 2>"$work/run.err" ||
  fail "the rerun failed: $(tail -3 "$work/run.err")"
check_folder
[[ -s $work/now.sha256 ]] || fail "the rerun wrote no product"
compgen -G "$staging_pattern" >/dev/null && fail "a staging folder is left after the rerun"
echo "killed at $points points: ${phases[before]} before the stages, ${phases[stages]} during" \
  "the stages, ${phases[writing]} while writing the run folder, ${phases[after]} after the end;" \
  "every folder held none or all of a run's products; the rerun's $count products equal the" \
  "clean run's"

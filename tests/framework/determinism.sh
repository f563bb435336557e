#!/usr/bin/env bash
# The same pipeline, inputs and seeds give byte-identical products: three runs, one with
# --jobs 1 and every thread-count parameter named on the command line set to 1, two with
# --jobs 2 and those parameters set to 2; the SHA-256 of every product is compared.
#   determinism.sh LARMOR PIPELINE WORK THREAD_PARAM...   (e.g. flight.threads)
set -uo pipefail
larmor=$1 pipeline=$2 work=$3
shift 3
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
rm -rf "$work" && mkdir -p "$work" || fail "cannot make $work"
products_of() {
  (cd "$1" && find . -maxdepth 1 -type f ! -name provenance.json ! -name larmor.log \
    -printf '%f\n' | LC_ALL=C sort | xargs -r sha256sum)
}
run() {  # NAME JOBS THREADS
  local sets=()
  for param in "${thread_params[@]}"; do sets+=(--set "$param=$3"); done
  "$larmor" run "$pipeline" --out "$work/$1" --jobs "$2" "${sets[@]}" >/dev/null \
    2>"$work/$1.err" || fail "run $1 failed: $(tail -3 "$work/$1.err")"
  products_of "$work/$1" >"$work/$1.sha256"
}
thread_params=("$@")
run one-thread 1 1
run two-threads 2 2
run two-threads-again 2 2
count=$(wc -l <"$work/one-thread.sha256")
[[ $count -gt 0 ]] || fail "no product"
cmp -s "$work/two-threads.sha256" "$work/two-threads-again.sha256" ||
  fail "products of two runs with the same command line differ:
$(diff "$work/two-threads.sha256" "$work/two-threads-again.sha256")"
# A report page shows the run's --set overrides, which name the thread counts here: it alone
# may differ between one and two threads (its figures may not).
without_page() { grep -v '  [^ .]*\.html$' "$1"; }
cmp -s <(without_page "$work/one-thread.sha256") <(without_page "$work/two-threads.sha256") ||
  fail "products of one and two threads differ:
$(diff <(without_page "$work/one-thread.sha256") <(without_page "$work/two-threads.sha256"))"
echo "$count products byte-identical in two runs with --jobs 2 and ${thread_params[*]:-no thread" \
  "parameter} = 2, and (all but the report page, which shows the overrides) with --jobs 1 and" \
  "= 1"

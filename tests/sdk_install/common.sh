# Sourced by the out-of-tree test scripts of this folder: what they share.
# fail MESSAGE [LOG]: says what failed, shows the end of LOG if given, and exits 1.
fail() {
  echo "FAIL: $1" >&2
  if [ $# -ge 2 ] && [ -f "$2" ]; then
    echo "---- $2 (last 40 lines) ----" >&2
    tail -n 40 "$2" >&2
  fi
  exit 1
}
# Only the installed plugin folder and --plugin-path may count, not the caller's environment.
unset LARMOR_PLUGIN_PATH

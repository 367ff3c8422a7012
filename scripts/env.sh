# Sourced by ./dem and ./test.sh: a project virtualenv (.venv) with what the build and the tests
# need that a fresh machine lacks: CMake >= 3.26 for the bundled HDF5 (Debian 12 ships 3.25),
# and h5py, pyh5md, numpy, pytest for the output checks. Installed once; later calls are instant.
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if [ ! -f "$venv/.deps-ok" ] || [ "$root/scripts/requirements.txt" -nt "$venv/.deps-ok" ]; then
  "$venv/bin/python" -m pip install --quiet --upgrade pip >/dev/null
  "$venv/bin/python" -m pip install --quiet -r "$root/scripts/requirements.txt"
  touch "$venv/.deps-ok"
fi
export PATH="$venv/bin:$PATH"

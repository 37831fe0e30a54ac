#!/usr/bin/env bash
# Sets the sinav workspace up from nothing, idempotently:
#   1. Debian's ROS 1 and pyode packages (apt-get, as root or through sudo),
#   2. a venv on /usr/bin/python3 with the system site packages (so rospy and pyode stay visible),
#   3. the pinned PyPI requirements (torch 2.13.0 CPU build),
#   4. the catkin workspace (catkin_make with the venv's interpreter),
#   5. an import check of everything the project needs.
# Each step records what it did; a second run only checks and takes well under a second.
#
# usage: ./setup.sh [--quiet] [--force]
#   --quiet  print nothing unless a step has to run or fails
#   --force  redo the pip and catkin steps even if nothing changed
set -euo pipefail

root="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")" && pwd)"
quiet=0
force=0
for arg in "$@"; do
  case "$arg" in
    --quiet) quiet=1 ;;
    --force) force=1 ;;
    -h|--help) sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "setup.sh: unknown argument '$arg' (see --help)" >&2; exit 2 ;;
  esac
done

say() { [[ $quiet == 1 ]] || echo "[sinav setup] $*"; }
step() { echo "[sinav setup] $*"; }
die() { echo "[sinav setup] ERROR: $*" >&2; exit 1; }

system_python=/usr/bin/python3
venv="$root/.venv"
python="$venv/bin/python"
logs="$root/logs"
build_stamp="$root/devel/.sinav-built"
pip_stamp="$venv/.sinav-requirements.sha256"

# --- 1. Debian packages (docs/design.md, Workspace and runtime) ----------------------------------
apt_packages=(
  ros-core python3-rospy python3-rosbag python3-actionlib python3-rostest python3-tf2-ros
  python3-genpy python3-genmsg python3-rosmsg rosbash catkin ros-message-generation
  ros-message-runtime
  python3-move-base-msgs ros-move-base-msgs python3-nav-msgs ros-nav-msgs
  python3-geometry-msgs ros-geometry-msgs python3-sensor-msgs ros-sensor-msgs ros-std-msgs
  python3-std-srvs ros-std-srvs ros-tf2-msgs ros-rosgraph-msgs ros-actionlib-msgs
  python3-diagnostic-msgs ros-diagnostic-msgs python3-dynamic-reconfigure
  libstd-msgs-dev libgeometry-msgs-dev libnav-msgs-dev
  python3-visualization-msgs ros-visualization-msgs python3-map-msgs ros-map-msgs
  python3-pyode python3-venv
)
missing=()
while read -r name status; do
  [[ $status == installed ]] || missing+=("$name")
done < <(for p in "${apt_packages[@]}"; do
  printf '%s %s\n' "$p" "$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null || echo absent)"
done)
if (( ${#missing[@]} )); then
  step "installing Debian packages: ${missing[*]}"
  sudo=()
  if [[ $EUID -ne 0 ]]; then
    command -v sudo >/dev/null || die "need root (or sudo) to apt-get install: ${missing[*]}"
    sudo=(sudo)
  fi
  mkdir -p "$logs"
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -q >"$logs/apt.log" 2>&1 || { tail -n 20 "$logs/apt.log" >&2; die "apt-get update failed (log: $logs/apt.log)"; }
  "${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}" >>"$logs/apt.log" 2>&1 \
    || { tail -n 20 "$logs/apt.log" >&2; die "apt-get install failed (log: $logs/apt.log)"; }
else
  say "Debian packages: all ${#apt_packages[@]} present"
fi

# --- 2. venv on the system interpreter ------------------------------------------------------------
[[ -x $system_python ]] || die "$system_python not found: Debian's ROS packages need Debian's python3"
if [[ ! -x $python ]] || ! grep -q "^include-system-site-packages = true" "$venv/pyvenv.cfg" 2>/dev/null \
   || [[ "$(sed -n 's/^home = //p' "$venv/pyvenv.cfg")" != "$(dirname "$system_python")" ]]; then
  step "creating venv $venv on $system_python (with system site packages)"
  rm -rf "$venv"
  "$system_python" -m venv --system-site-packages "$venv"
  rm -f "$pip_stamp"
fi

# --- 3. pinned PyPI requirements ------------------------------------------------------------------
req_hash="$(sha256sum "$root/requirements.txt" | cut -d' ' -f1)"
if [[ $force == 1 || ! -f $pip_stamp || "$(cat "$pip_stamp")" != "$req_hash" ]]; then
  step "pip install -r requirements.txt (torch CPU build; first time takes a minute)"
  mkdir -p "$logs"
  pip_args=(--disable-pip-version-check -q -r "$root/requirements.txt")
  # This machine kind keeps the torch CPU wheel on local disk; elsewhere pip asks the registry.
  [[ -d /opt/wheels ]] && pip_args+=(--find-links /opt/wheels)
  "$python" -m pip install "${pip_args[@]}" >"$logs/pip.log" 2>&1 \
    || { grep -v '^WARNING: Location' "$logs/pip.log" | tail -n 20 >&2; die "pip install failed (log: $logs/pip.log)"; }
  echo "$req_hash" >"$pip_stamp"
else
  say "PyPI requirements: up to date"
fi
ln -sf "$root/sinav" "$venv/bin/sinav"

# --- 4. catkin workspace --------------------------------------------------------------------------
needs_build=$force
# The executables are globbed at CMake configure time: a new or removed node needs a reconfigure.
executables="$(cd "$root" && find src -path '*/nodes/*' -o -path '*/scripts/*' | sort | sha256sum | cut -d' ' -f1)"
if [[ ! -f $build_stamp || ! -f $root/devel/setup.bash ]]; then
  needs_build=1
elif [[ "$(cat "$build_stamp")" != "$executables" ]]; then
  needs_build=1
elif [[ -n "$(find "$root/CMakeLists.txt" "$root/src" -newer "$build_stamp" \
        \( -name package.xml -o -name CMakeLists.txt -o -name '*.msg' -o -name '*.srv' \
           -o -name setup.py -o -name '*.in' \) -print -quit)" ]]; then
  needs_build=1
fi
if [[ $needs_build == 1 ]]; then
  step "catkin_make (interpreter $python)"
  mkdir -p "$logs"
  (cd "$root" && catkin_make --source . --force-cmake -DPYTHON_EXECUTABLE="$python" \
      -DCATKIN_ENABLE_TESTING=OFF -DCMAKE_BUILD_TYPE=Release) >"$logs/catkin_make.log" 2>&1 \
    || { tail -n 30 "$logs/catkin_make.log" >&2; die "catkin_make failed (log: $logs/catkin_make.log)"; }
  echo "$executables" >"$build_stamp"
  check_imports=1
else
  say "catkin workspace: built"
  check_imports=$force
fi

# --- 5. import check (only after something changed) -----------------------------------------------
if [[ $check_imports == 1 ]]; then
  set +u
  # shellcheck disable=SC1091
  source "$root/devel/setup.bash"
  set -u
  "$python" - <<'EOF' || die "import check failed (run ./sinav doctor for details)"
import importlib
for name in ("rospy", "rosbag", "actionlib", "ode", "torch", "numpy", "scipy", "sklearn", "filterpy",
             "rosbags", "gymnasium", "ray", "sinav_msgs.msg", "sinav_msgs.srv", "sinav_core", "sinav_sim"):
    importlib.import_module(name)
EOF
  step "ready: source $root/devel/setup.bash (puts the venv first on PATH) or use $root/sinav"
fi

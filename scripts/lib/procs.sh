# Helpers of scripts/launch.sh and scripts/add_sampler.sh (sourced): the set's private run
# folder, and pid files that name their process (pid, start time, name) so that no signal goes
# to a process that merely reuses a pid or that a planted file names.

# The marker a run folder holds from the moment this script made it; a folder without one is
# not ours and is never used, emptied or removed.
RUN_MARKER=.rpo-run-folder

# The run folder of prefix $1: $RPO_RUN_DIR, else rpo-run-<uid>-<prefix>-<hash> under
# $XDG_RUNTIME_DIR (or /tmp), the hash of the exact prefix telling apart prefixes that read the
# same once their slashes are replaced (`a/b` and `a_b`). Created mode 0700 by one mkdir (which
# never follows a planted symlink) and marked; an existing one must be a real, private folder of
# ours that holds the marker, or it is refused before anything in it is touched.
run_dir_for() {
  local prefix=$1 dir hash
  hash=$(printf '%s' "$prefix" | sha256sum | cut -c1-12)
  dir=${RPO_RUN_DIR:-${XDG_RUNTIME_DIR:-/tmp}/rpo-run-$(id -u)-${prefix//\//_}-$hash}
  if [ ! -e "$dir" ] && [ ! -L "$dir" ]; then
    mkdir -p -- "$(dirname -- "$dir")"
    (umask 077 && mkdir -m 700 -- "$dir") || { echo "error: cannot create run folder $dir" >&2; return 1; }
    printf 'run folder of scripts/launch.sh, prefix %s\n' "$prefix" > "$dir/$RUN_MARKER"
  fi
  if [ -L "$dir" ] || [ ! -d "$dir" ] || [ ! -O "$dir" ]; then
    echo "error: run folder $dir is not a folder of yours (a symlink or someone else's); remove it or set RPO_RUN_DIR" >&2
    return 1
  fi
  if [ ! -f "$dir/$RUN_MARKER" ] || [ -L "$dir/$RUN_MARKER" ]; then
    echo "error: $dir was not made by scripts/launch.sh (it holds no $RUN_MARKER); name a new folder in RPO_RUN_DIR" >&2
    return 1
  fi
  chmod 700 -- "$dir"
  printf '%s\n' "$dir"
}

# Removes run folder $1 and what the scripts made in it (pid files, logs, the marker), if it
# holds nothing else; fails, touching nothing, if it does (or holds no marker).
remove_run_dir() {
  local dir=$1 f
  [ -f "$dir/$RUN_MARKER" ] || return 1
  for f in "$dir"/* "$dir"/.[!.]* "$dir"/..?*; do
    [ -e "$f" ] || [ -L "$f" ] || continue
    case "$f" in
      "$dir/$RUN_MARKER") ;;
      *.pid|*.log) [ -f "$f" ] && [ ! -L "$f" ] || return 1 ;;
      *) return 1 ;;
    esac
  done
  rm -f -- "$dir"/*.pid "$dir"/*.log "$dir/$RUN_MARKER"
  rmdir -- "$dir"
}

# A private working folder $1 for cached data: created mode 0700 if missing; an existing one must
# be a real folder of yours that no one else can write, or it is refused (a folder another user
# prepared could hold data that ends up in models).
private_dir() {
  local dir=$1
  if [ ! -e "$dir" ] && [ ! -L "$dir" ]; then
    mkdir -p -- "$(dirname -- "$dir")"
    (umask 077 && mkdir -m 700 -- "$dir") || { echo "error: cannot create $dir" >&2; return 1; }
  fi
  if [ -L "$dir" ] || [ ! -d "$dir" ] || [ ! -O "$dir" ]; then
    echo "error: $dir is not a folder of yours (a symlink or someone else's); remove it or pass --work DIR" >&2
    return 1
  fi
  if [ -n "$(find "$dir" -maxdepth 0 -perm /022)" ]; then
    echo "error: $dir can be written by others (mode $(stat -c %a "$dir")); chmod 700 it or pass --work DIR" >&2
    return 1
  fi
}

# Start time (clock ticks since boot) and name of process $1, as "START NAME"; fails if none.
proc_identity() {
  local stat rest
  stat=$(cat "/proc/$1/stat" 2>/dev/null) || return 1
  rest=${stat##*) }
  # Fields after the name: state(3) ... starttime(22) = the 20th word of the rest.
  set -- $rest
  [ "$1" != Z ] && [ "$1" != X ] || return 1
  printf '%s %s\n' "${20}" "$(cat "/proc/${stat%% *}/comm" 2>/dev/null)"
}

# Writes pid file $1 for process $2: "PID START NAME". NAME is $3 when given (the binary a
# just-forked child is about to exec: its name changes then, its start time does not).
write_pid_file() {
  local id start name
  id=$(proc_identity "$2") || id="0 ?"
  start=${id%% *}
  name=${3:-${id#* }}
  printf '%s %s %s\n' "$2" "$start" "${name:0:15}" > "$1"
}

# The pid of pid file $1 if that process still runs and is the one the file was written for
# (same start time and name); fails otherwise. Never signal a pid this did not print.
owned_pid() {
  local pid start name now
  read -r pid start name < "$1" 2>/dev/null || return 1
  [[ "$pid" =~ ^[0-9]+$ ]] && [ "$pid" -gt 1 ] || return 1
  now=$(proc_identity "$pid") || return 1
  [ "${now%% *}" = "$start" ] || return 1
  # A child between fork and exec still bears its parent's name: wait for the exec.
  for _ in 1 2 3 4 5 6 7 8 9 10; do
    [ "${now#* }" = "$name" ] && { printf '%s\n' "$pid"; return 0; }
    sleep 0.01
    now=$(proc_identity "$pid") || return 1
  done
  return 1
}

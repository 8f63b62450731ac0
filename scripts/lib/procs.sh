# Helpers of scripts/launch.sh and scripts/add_sampler.sh (sourced): the set's private run
# folder, and pid files that name their process (pid, start time, name) so that no signal goes
# to a process that merely reuses a pid or that a planted file names.

# The run folder of prefix $1: $RPO_RUN_DIR, else rpo-run-<uid>-<prefix> under
# $XDG_RUNTIME_DIR (or /tmp). Created mode 0700 by one mkdir (which never follows a planted
# symlink); an existing one must be a real folder of ours, private, or it is refused.
run_dir_for() {
  local prefix=$1 dir
  dir=${RPO_RUN_DIR:-${XDG_RUNTIME_DIR:-/tmp}/rpo-run-$(id -u)-${prefix//\//_}}
  if [ ! -e "$dir" ] && [ ! -L "$dir" ]; then
    mkdir -p -- "$(dirname -- "$dir")"
    (umask 077 && mkdir -m 700 -- "$dir") || { echo "error: cannot create run folder $dir" >&2; return 1; }
  fi
  if [ -L "$dir" ] || [ ! -d "$dir" ] || [ ! -O "$dir" ]; then
    echo "error: run folder $dir is not a folder of yours (a symlink or someone else's); remove it or set RPO_RUN_DIR" >&2
    return 1
  fi
  chmod 700 -- "$dir"
  printf '%s\n' "$dir"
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

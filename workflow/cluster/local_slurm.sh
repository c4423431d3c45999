#!/usr/bin/env bash
# A SLURM cluster of one node on this machine, for trying the workflow's cluster path
# (docs/cluster.md): munged, MariaDB, slurmdbd (so that sacct lists the jobs), slurmctld and
# slurmd, run from one state folder on ports of their own, with no cgroup or systemd
# requirement. Run it as root (sudo); submit as any user.
#
#   sudo workflow/cluster/local_slurm.sh up       start it (nothing to do if it is up)
#   workflow/cluster/local_slurm.sh profile [FOLDER]  the local variant of workflow/profiles/slurm: print its folder
#   workflow/cluster/local_slurm.sh status        daemons, node and partition (exit 3 if a daemon is down)
#   sudo workflow/cluster/local_slurm.sh down     stop every daemon (the state folder, job history included, stays)
#   sudo workflow/cluster/local_slurm.sh purge    down, then delete the state folder
#
# Needs the Debian/Ubuntu packages slurm-wlm, slurmdbd, munge and mariadb-server
# (apt-get install slurm-wlm slurmdbd munge mariadb-server); their system services are not used.
# Outside the state folder it writes one thing, the link /etc/slurm/slurm.conf to its
# configuration, while the cluster is up: the executor plugin's job step drops SLURM_CONF
# from the environment of its srun, so srun must find the configuration where every SLURM
# client looks first. It refuses to start where /etc/slurm/slurm.conf is another cluster's.
# Settings (environment): LOCAL_SLURM_DIR (state folder, default /tmp/local-slurm),
# LOCAL_SLURM_PORT (first of four TCP ports, default 16817), LOCAL_SLURM_CPUS and
# LOCAL_SLURM_MEM_MB (the node's CPUs and memory, default: what `slurmd -C` finds),
# LOCAL_SLURM_ACCOUNT and LOCAL_SLURM_PARTITION (default: local, local).
set -euo pipefail

D=${LOCAL_SLURM_DIR:-/tmp/local-slurm}
PORT=${LOCAL_SLURM_PORT:-16817}
ACCOUNT=${LOCAL_SLURM_ACCOUNT:-local}
PARTITION=${LOCAL_SLURM_PARTITION:-local}
CLUSTER=local
NODE=$(hostname -s)
CONF=$D/etc/slurm.conf
SYSCONF=/etc/slurm/slurm.conf
MYSQL_SOCK=$D/run/mysql.sock
DAEMONS=(munged mariadbd slurmdbd slurmctld slurmd)   # start order
# the users who may submit: root and, under sudo, the one who called it
USERS=(root)
if [ -n "${SUDO_USER:-}" ] && [ "$SUDO_USER" != root ]; then USERS+=("$SUDO_USER"); fi

# the daemons live in /usr/sbin, which a user's PATH may lack
PATH=$PATH:/usr/sbin

die() { echo "local_slurm: $*" >&2; exit 1; }
say() { echo "local_slurm: $*"; }

need_root() { [ "$(id -u)" -eq 0 ] || die "'$1' starts or stops daemons as root: run it with sudo"; }

need_programs() {
    local missing=() p
    for p in munged mungekey mariadbd mariadb-install-db mariadb slurmdbd slurmctld slurmd sbatch sacct sacctmgr sinfo scontrol; do
        command -v "$p" >/dev/null 2>&1 || missing+=("$p")
    done
    [ ${#missing[@]} -eq 0 ] || die "missing programs: ${missing[*]}; install the packages: apt-get install slurm-wlm slurmdbd munge mariadb-server"
}

pidfile() { echo "$D/run/$1.pid"; }

running() {  # running NAME: the daemon's pid file names a live process of that program
    local f p
    f=$(pidfile "$1")
    [ -s "$f" ] && [ -r "$f" ] || return 1
    p=$(cat "$f")
    # /proc, not kill -0: a user's status sees root's daemons too
    [ -n "$p" ] && [ -d "/proc/$p" ] || return 1
    # a reused pid of another program does not count
    [ -r "/proc/$p/comm" ] && grep -q "${1:0:15}" "/proc/$p/comm"
}

all_running() { local d; for d in "${DAEMONS[@]}"; do running "$d" || return 1; done; }

wait_for() {  # wait_for SECONDS WHAT COMMAND...: retry the command until it succeeds
    local t=$1 what=$2 i
    shift 2
    for ((i = 0; i < t * 2; i++)); do
        if "$@" >/dev/null 2>&1; then return 0; fi
        sleep 0.5
    done
    die "$what did not come up within ${t} s; see the logs in $D/log"
}

ours() { [ -L "$SYSCONF" ] && [ "$(readlink "$SYSCONF")" = "$CONF" ]; }

link_conf() {
    if [ -e "$SYSCONF" ] || [ -L "$SYSCONF" ]; then
        ours && return 0
        die "$SYSCONF exists and is not this script's link to $CONF: this machine has a SLURM configuration of its own (use that cluster, or move the file away)"
    fi
    mkdir -p "$(dirname "$SYSCONF")"
    ln -s "$CONF" "$SYSCONF"
}

write_config() {
    local line
    line=$(slurmd -C 2>/dev/null | head -1) || die "slurmd -C failed: cannot read this machine's CPUs and memory"
    CPUS=${LOCAL_SLURM_CPUS:-$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$line")}
    MEM=${LOCAL_SLURM_MEM_MB:-$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$line")}
    [ -n "$CPUS" ] && [ -n "$MEM" ] || die "could not read CPUs and RealMemory from 'slurmd -C': $line"
    mkdir -p "$D"/{etc,run,log,state,spool,munge,mysql}
    # munged wants its socket's folder open to all and its key closed; clients of every user read slurm.conf
    chmod 755 "$D" "$D/etc" "$D/run"
    chmod 700 "$D/munge" "$D/mysql" "$D/state"
    [ -s "$D/munge/dbpass" ] || (umask 077; head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n' >"$D/munge/dbpass")
    DBPASS=$(cat "$D/munge/dbpass")
    cat >"$CONF" <<EOF
# written by workflow/cluster/local_slurm.sh: one node, $CPUS CPUs, $MEM MB
ClusterName=$CLUSTER
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=root
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$D/run/munge.socket
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$(pidfile slurmctld)
SlurmdPidFile=$(pidfile slurmd)
SlurmctldLogFile=$D/log/slurmctld.log
SlurmdLogFile=$D/log/slurmd.log
# no cgroups: processes tracked through /proc, no CPU binding, memory not enforced
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=5
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=127.0.0.1
AccountingStoragePort=$((PORT + 2))
# the munge socket of the connection to slurmdbd
AccountingStoragePass=$D/run/munge.socket
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SlurmdParameters=config_overrides
ReturnToService=2
MinJobAge=300
KillWait=30
MpiDefault=none
SwitchType=switch/none
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    chmod 644 "$CONF"
    (umask 077; cat >"$D/etc/slurmdbd.conf" <<EOF
# written by workflow/cluster/local_slurm.sh
AuthType=auth/munge
AuthInfo=socket=$D/run/munge.socket
DbdHost=localhost
DbdAddr=127.0.0.1
DbdPort=$((PORT + 2))
SlurmUser=root
PidFile=$(pidfile slurmdbd)
LogFile=$D/log/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$((PORT + 3))
StorageUser=slurm
StoragePass=$DBPASS
StorageLoc=slurm_acct_db
EOF
    )
}

start_munged() {
    [ -s "$D/munge/munge.key" ] || mungekey --create --keyfile="$D/munge/munge.key" >/dev/null
    chmod 600 "$D/munge/munge.key"
    munged --key-file="$D/munge/munge.key" --socket="$D/run/munge.socket" \
        --pid-file="$(pidfile munged)" --log-file="$D/log/munged.log" --seed-file="$D/munge/munged.seed" \
        || die "munged did not start; see $D/log/munged.log"
    wait_for 10 munged munge -n -S "$D/run/munge.socket"
}

sql() { mariadb --no-defaults -S "$MYSQL_SOCK" -u root -e "$1"; }

start_mariadbd() {
    if [ ! -d "$D/mysql/mysql" ]; then
        mariadb-install-db --no-defaults --user=root --datadir="$D/mysql" \
            --auth-root-authentication-method=socket --skip-test-db >"$D/log/mariadb-install.log" 2>&1 \
            || die "mariadb-install-db failed; see $D/log/mariadb-install.log"
    fi
    rm -f "$MYSQL_SOCK"
    (mariadbd --no-defaults --user=root --datadir="$D/mysql" --socket="$MYSQL_SOCK" \
        --port=$((PORT + 3)) --bind-address=127.0.0.1 --pid-file="$(pidfile mariadbd)" \
        --log-error="$D/log/mariadbd.log" --innodb-buffer-pool-size=64M </dev/null >/dev/null 2>&1 &)
    wait_for 60 mariadbd sql "SELECT 1"
    sql "CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY '$DBPASS';
         GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';"
}

start_slurmdbd() {
    # slurmdbd reads the slurmdbd.conf beside $SLURM_CONF
    SLURM_CONF=$CONF slurmdbd || die "slurmdbd did not start; see $D/log/slurmdbd.log"
    wait_for 60 slurmdbd sacctmgr -n list cluster
}

accounts() {  # the cluster, its account and the users in it (each once)
    local u
    sacctmgr -n -P list cluster format=cluster | grep -qx "$CLUSTER" || sacctmgr -i add cluster "$CLUSTER" >/dev/null
    sacctmgr -n -P list account format=account | grep -qx "$ACCOUNT" \
        || sacctmgr -i add account "$ACCOUNT" cluster="$CLUSTER" description="local SLURM" organization=local >/dev/null
    for u in "${USERS[@]}"; do
        sacctmgr -n -P list association cluster="$CLUSTER" account="$ACCOUNT" user="$u" format=user | grep -qx "$u" \
            || sacctmgr -i add user "$u" account="$ACCOUNT" cluster="$CLUSTER" >/dev/null
    done
}

start_slurmctld() {
    slurmctld || die "slurmctld did not start; see $D/log/slurmctld.log"
    wait_for 30 slurmctld scontrol ping
}

node_ready() { sinfo -h -n "$NODE" -o %T | grep -Eq '^(idle|mixed|allocated)'; }

start_slurmd() {
    slurmd || die "slurmd did not start; see $D/log/slurmd.log"
    wait_for 60 "node $NODE (slurmd)" node_ready
}

up() {
    need_root up
    need_programs
    if [ -f "$CONF" ] && ours && all_running; then
        accounts
        say "already up: partition '$PARTITION', account '$ACCOUNT' (users: ${USERS[*]}), state in $D"
        return 0
    fi
    local d
    write_config
    link_conf
    for d in "${DAEMONS[@]}"; do
        running "$d" || "start_$d"
        if [ "$d" = slurmdbd ]; then accounts; fi
    done
    chmod 644 "$D"/run/*.pid
    profile >/dev/null
    say "up: node $NODE with $CPUS CPUs and $MEM MB, partition '$PARTITION', account '$ACCOUNT' (users: ${USERS[*]}), state in $D"
}

stop_one() {  # stop_one NAME: SIGTERM, then up to 30 s for it to end
    local p i
    running "$1" || { rm -f "$(pidfile "$1")"; return 0; }
    p=$(cat "$(pidfile "$1")")
    kill "$p"
    for ((i = 0; i < 60; i++)); do
        kill -0 "$p" 2>/dev/null || { rm -f "$(pidfile "$1")"; return 0; }
        sleep 0.5
    done
    die "$1 (pid $p) did not stop within 30 s"
}

down() {
    need_root down
    local i n=0
    if [ -d "$D" ]; then
        # jobs still queued or running are cancelled first, so that no job outlives slurmd
        if running slurmctld && ours && [ -n "$(squeue -h -o %i 2>/dev/null)" ]; then
            squeue -h -o %i | xargs -r scancel 2>/dev/null || true
            sleep 3
        fi
        for ((i = ${#DAEMONS[@]} - 1; i >= 0; i--)); do
            if running "${DAEMONS[$i]}"; then n=$((n + 1)); fi
            stop_one "${DAEMONS[$i]}"
        done
    fi
    local link=""
    if ours; then rm -f "$SYSCONF"; link=", $SYSCONF removed"; fi
    if [ "$n" -eq 0 ]; then say "down (nothing was running$link)"; else say "down: $n daemons stopped$link, state kept in $D"; fi
}

# The local variant of the cluster profile: workflow/profiles/slurm/config.yaml with its two
# commented settings slurm_account and slurm_partition set to this cluster's, and a 5 s first
# status check (the plugin's default, 40 s, suits a busy cluster, not jobs of seconds).
profile() {
    local src out
    src=$(cd "$(dirname "${BASH_SOURCE[0]}")/../profiles/slurm" && pwd)/config.yaml
    [ -f "$src" ] || die "no cluster profile at $src"
    grep -q '^  # slurm_account: ' "$src" && grep -q '^  # slurm_partition: ' "$src" \
        || die "$src lacks the lines '  # slurm_account: ...' and '  # slurm_partition: ...' under default-resources"
    out=${1:-$D/profile}
    if [ -z "${1:-}" ] && [ ! -w "$D" ] && [ -f "$out/config.yaml" ]; then
        echo "$out"   # the one `up` wrote (the state folder is root's)
        return 0
    fi
    mkdir -p "$out" || die "cannot write $out: give a folder of yours (profile FOLDER)"
    {
        echo "# written by workflow/cluster/local_slurm.sh profile from $src"
        sed -e "s|^  # slurm_account: .*|  slurm_account: \"$ACCOUNT\"|" \
            -e "s|^  # slurm_partition: .*|  slurm_partition: \"$PARTITION\"|" "$src"
        echo "slurm-init-seconds-before-status-checks: 5"
    } >"$out/config.yaml"
    echo "$out"
}

status() {
    local d rc=0
    for d in "${DAEMONS[@]}"; do
        if running "$d"; then echo "$d: running (pid $(cat "$(pidfile "$d")"))"; else echo "$d: not running"; rc=3; fi
    done
    if [ "$rc" -eq 0 ]; then
        ours || { echo "$SYSCONF is not the link to $CONF"; return 3; }
        sinfo -o "%P %a %l %D %c %m %T %N"
    fi
    return "$rc"
}

case "${1:-}" in
    up) up ;;
    down) down ;;
    purge) down; rm -rf "$D"; say "purged $D" ;;
    status) status ;;
    profile) profile "${2:-}" ;;
    *) echo "usage: $0 up|down|status|profile [FOLDER]|purge" >&2; exit 2 ;;
esac

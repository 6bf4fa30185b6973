#!/usr/bin/env bash
# deploy/slurm/ddq-train.sbatch on a real single-node Slurm: munged, slurmctld and
# slurmd from Debian's slurm-wlm, started here, inside a network namespace of this test's own
# (loopback, plus a veth with a 198.51.100.0/24 address so that getaddrinfo's AI_ADDRCONFIG
# finds an address), so nothing reaches the host's network. The job trains 200 episodes with
# the learner and two actors as srun tasks, with the run's own DDS Security files, and the test
# checks the results; then jobs with a killed actor, a killed learner (requeued) and a learner
# group. Slurm holds a requeued job until its old credential has expired and then starts it at
# its next scheduling pass, so credentials expire after 20 s (cred_expire, default 120) and the
# scheduler passes every 2 s (sched_interval, default 60).
# Usage: slurm_test.sh SOURCE_DIR DDQ_BINARY. Exit 77 (skipped) where the daemons cannot run.
set -euo pipefail
src=$1
bin=$2
skip() { echo "SKIP: $*" >&2; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "needs root (network namespace, slurmd)"
for c in munged slurmctld slurmd sbatch sinfo scontrol nsenter ip fast-discovery-server; do
  command -v "$c" >/dev/null || skip "$c is not installed (scripts/setup installs slurm-wlm and munge)"
done

ns=ddq-slurm-$$
dir=$(mktemp -d /tmp/ddq-slurm-test.XXXXXX)
export SLURM_CONF=$dir/slurm.conf
in_ns() { nsenter --net="/var/run/netns/$ns" "$@"; }
cleanup() {
  set +e
  in_ns scancel --full --quiet -u root 2>/dev/null
  for p in slurmd slurmctld munged; do
    [ -f "$dir/$p.pid" ] && kill "$(cat "$dir/$p.pid")" 2>/dev/null
  done
  sleep 1
  ip netns delete "$ns" 2>/dev/null
  if [ "${keep:-0}" = 1 ]; then echo "kept $dir" >&2; else rm -rf "$dir"; fi
}
trap cleanup EXIT
ip netns add "$ns" 2> "$dir/netns.err" || skip "'ip netns add' fails here: $(cat "$dir/netns.err")"
# `ip netns add` can succeed where `ip netns exec` cannot (it needs a mount namespace).
ip netns exec "$ns" true 2> "$dir/netns.err" ||
  skip "'ip netns exec' fails here (no mount namespace?): $(cat "$dir/netns.err")"
ip netns exec "$ns" ip link set lo up
ip netns exec "$ns" ip link add ddqs0 type veth peer name ddqs1
ip netns exec "$ns" ip addr add 198.51.100.31/24 dev ddqs0
ip netns exec "$ns" ip link set ddqs0 up
ip netns exec "$ns" ip link set ddqs1 up

mkdir -p "$dir/state" "$dir/spool" "$dir/log"
head -c 1024 /dev/urandom > "$dir/munge.key"
chmod 400 "$dir/munge.key"
in_ns munged --force --socket="$dir/munge.sock" --key-file="$dir/munge.key" \
  --pid-file="$dir/munged.pid" --log-file="$dir/munged.log" --seed-file="$dir/munge.seed" ||
  skip "munged does not start here: $(tail -n 3 "$dir/munged.log" 2>/dev/null)"

node=$(hostname -s)
cpus=$(( $(nproc) < 4 ? 4 : $(nproc) ))
cat > "$SLURM_CONF" <<CONF
ClusterName=ddqtest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge.sock,cred_expire=20
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/builtin
SchedulerParameters=sched_interval=2
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmdParameters=config_overrides
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=ddq Nodes=$node Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE:4
CONF
in_ns slurmctld -f "$SLURM_CONF" || skip "slurmctld does not start here: $(tail -n 5 "$dir/log/slurmctld.log")"
in_ns slurmd -f "$SLURM_CONF" || skip "slurmd does not start here: $(tail -n 5 "$dir/log/slurmd.log")"
state=""
for _ in $(seq 1 60); do
  state=$(in_ns sinfo -h -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || skip "the Slurm node did not come up (state '$state'): $(tail -n 5 "$dir/log/slurmd.log")"

run=$dir/run
export DDQ_BIN=$bin DDQ_RUN_DIR=$run DDQ_LEARNER_ADDR=127.0.0.1 DDQ_ACTOR_ADDR=127.0.0.1 DDQ_PEERS=127.0.0.1
export DDQ_DOMAIN=142 DDQ_EPISODES=200
export DDQ_SETS="run.arenas=4 learner.learning_starts=500 learner.planning_steps=1 train.eval_interval=100 train.eval_episodes=5"
# Three tasks on one node: the learner's, and two actors. The node is configured with at least 4
# CPUs (config_overrides), however many cores the machine has.
set +e
in_ns timeout 300 sbatch --wait --nodes=1 --ntasks=3 --ntasks-per-node=3 --output="$dir/job.out" \
  "$src/deploy/slurm/ddq-train.sbatch" > "$dir/sbatch.out" 2>&1
rc=$?
set -e
fail() {
  echo "FAIL: $*" >&2
  for f in "$dir/sbatch.out" "$dir/job.out" "$run/logs/learner.log" "$dir/log/slurmd.log"; do
    echo "--- $f" >&2; tail -n 30 "$f" >&2 2>/dev/null
  done
  exit 1
}
[ "$rc" -eq 0 ] || fail "sbatch --wait exited with $rc"
python3 - "$run" <<'PY' || fail "the job's results are not what they should be"
import json, sys, os
run = sys.argv[1]
learner = json.load(open(f"{run}/logs/learner.json"))
assert learner["state"] == "finished", learner["state"]
assert learner["episodes"] == 200, learner["episodes"]
assert learner["actors_seen"] == 2, learner["actors_seen"]
assert learner["q_updates"] > 0
for i in (0, 1):
    a = json.load(open(f"{run}/logs/actor-{i}.json"))
    assert a["actor"] == i, a
    assert a["learner_finished"], a
    assert a["episodes"] > 0, a
    assert os.path.getsize(f"{run}/logs/actor-{i}.log") > 0
for f in ("final.ddq", "best.ddq", "progress.csv", "curve.png", "logs/learner.log"):
    assert os.path.exists(f"{run}/{f}"), f
print(f"slurm job: {learner['episodes']} episodes, {learner['actors_seen']} actors, "
      f"{learner['q_updates']} Q updates")
PY
grep -q "ddq-train: learner exited with 0" "$dir/job.out" || fail "the batch script did not end cleanly"
# Secured as it comes: the run's PKI on the run folder, keys 0600, and every process with it.
grep -q "DDS Security on ($run/pki)" "$dir/job.out" || fail "the job did not run with DDS Security"
[ "$(stat -c %a "$run/pki/ca.key.pem")" = 600 ] || fail "the CA's key is not mode 0600"
[ "$(stat -c %a "$run/pki")" = 700 ] || fail "the PKI folder is not mode 0700"
grep -q "with DDS Security (.*, as learner," "$run/logs/learner.log" || fail "the learner ran without DDS Security"
for i in 0 1; do
  grep -q "with DDS Security (.*, as actor," "$run/logs/actor-$i.log" || fail "actor $i ran without DDS Security"
done

# Submits the job into run folder $1 (output $dir/$2.out) and waits for it (at most $3 s); as it
# runs, for up to $4 s, once the command $5 succeeds, kills with SIGKILL the process whose
# command line has $6. Sets `killed` to that pid (empty if never seen) and `rc` to sbatch's exit
# code.
job_with_kill() {
  local out=$2 limit=$3 poll=$4 ready=$5 pattern=$6 job
  export DDQ_RUN_DIR=$1
  set +e
  in_ns timeout "$limit" sbatch --wait --nodes=1 --ntasks=3 --ntasks-per-node=3 \
    --output="$dir/$out.out" "$src/deploy/slurm/ddq-train.sbatch" > "$dir/sbatch-$out.out" 2>&1 &
  job=$!
  killed=""
  for _ in $(seq 1 $((poll * 10))); do
    if eval "$ready" > /dev/null 2>&1; then
      pid=$(pgrep -f "$pattern" | head -n 1 || true)
      if [ -n "$pid" ]; then kill -9 "$pid"; killed=$pid; break; fi
    fi
    sleep 0.1
  done
  wait "$job"
  rc=$?
  set -e
}
# The learner of the job in run folder $1 finished its budget of $2 episodes.
expect_finished() {
  python3 - "$1" "$2" <<'PY'
import json, sys
learner = json.load(open(f"{sys.argv[1]}/logs/learner.json"))
assert learner["state"] == "finished" and learner["episodes"] == int(sys.argv[2]), learner
PY
}

# Supervision: an actor killed mid-job (once it has its first weights) is started again in its
# task, with its id, and the job still finishes cleanly.
run2=$dir/run2
export DDQ_DOMAIN=143 DDQ_EPISODES=4000
job_with_kill "$run2" job2 300 60 "grep -q 'first weights' '$run2/logs/actor-1.log'" \
  "ddq actor --id 1 --actors 2 --learners 1 --endpoints $run2/"
run=$run2
[ -n "$killed" ] || fail "actor 1 of the second job was never seen running"
[ "$rc" -eq 0 ] || fail "the job with a killed actor: sbatch --wait exited with $rc"
grep -q "ddq-train: actor 1 exited with 137; restarting it in 1 s (restart 1)" "$dir/job2.out" ||
  fail "the killed actor was not restarted"
[ -s "$run2/logs/actor-1.log.1" ] || fail "the restarted actor has no log of its own"
grep -q "ddq-train: learner exited with 0" "$dir/job2.out" || fail "the second job did not end cleanly"
expect_finished "$run2" 4000 || fail "the second job's results are not what they should be"

# A learner killed mid-job (after its first checkpoint, the first eval point's, so there is one
# to resume) requeues it (the script's own `scontrol requeue`): the job starts again, the
# learner resumes from the newest checkpoint, with logs of its own, and the job finishes its
# budget. sbatch --wait follows the job through its requeue.
run3=$dir/run3
export DDQ_DOMAIN=144 DDQ_EPISODES=3000
job_with_kill "$run3" job3 400 120 "ls '$run3'/checkpoints/*.ddq" "ddq learner --out $run3 "
run=$run3
[ -n "$killed" ] || fail "the third job's learner never wrote a checkpoint"
[ "$rc" -eq 0 ] || fail "the job with a killed learner: sbatch --wait exited with $rc"
[ "$(cat "$run3/requeues" 2>/dev/null)" = 1 ] || fail "the job was not requeued once (requeues: $(cat "$run3/requeues" 2>/dev/null))"
grep -q "ddq-train: the learner died (exit 137); requeueing the job (1 of 5)" "$dir/job3.out" ||
  fail "the killed learner did not requeue the job"
grep -q "ddq-train: learner exited with 0" "$dir/job3.out" || fail "the requeued job did not end cleanly"
grep -q "resumed from .* at episode" "$run3/logs/learner.log.1" ||
  fail "the requeued job's learner did not resume from a checkpoint"
expect_finished "$run3" 3000 || fail "the requeued job's results are not what they should be"

# A learner group (DDQ_LEARNERS=2): the script's learner starts its two members under mpirun on
# the first node; actor K feeds member K mod 2, and the job finishes its budget with both
# members' checkpoints.
run4=$dir/run4
export DDQ_RUN_DIR=$run4 DDQ_DOMAIN=189 DDQ_EPISODES=300 DDQ_LEARNERS=2
set +e
in_ns timeout 300 sbatch --wait --nodes=1 --ntasks=3 --ntasks-per-node=3 --output="$dir/job4.out" \
  "$src/deploy/slurm/ddq-train.sbatch" > "$dir/sbatch-job4.out" 2>&1
rc=$?
set -e
unset DDQ_LEARNERS
run=$run4
[ "$rc" -eq 0 ] || fail "the group's job: sbatch --wait exited with $rc"
grep -q "ddq-train: learner exited with 0" "$dir/job4.out" || fail "the group's job did not end cleanly"
expect_finished "$run4" 300 || fail "the group's job's results are not what they should be"
grep -q "member 1 of a group of 2" "$run4/logs/learner.log" || fail "the job's learner was not a group of 2"
ls "$run4"/member-1/checkpoints/*.ddq > /dev/null 2>&1 || fail "member 1 wrote no checkpoint"

echo "PASS: deploy/slurm/ddq-train.sbatch on single-node Slurm"

#!/usr/bin/env bash
# A ddq training job on Slurm (docs/DEPLOY.md). The batch step runs on the job's first node.
# There it makes the run's DDS Security files (once, on the shared run folder; a requeued or
# resubmitted job reuses them) and starts the learner; the actors are srun tasks on the other
# nodes (on the first one too when the job has a single node), one per task, and each takes its
# actor id from SLURM_PROCID. Every process joins with its role's identity, and discovery goes
# by unicast to the job's nodes (Fast DDS 2.9 cannot run its discovery server with DDS
# Security). DDQ_ALLOW_INSECURE=1 runs without security, through a discovery server. The learner ends the job when it reaches its
# budget; the actors exit when they hear that. scancel (SIGTERM) makes the learner write its
# final checkpoint, and a resubmitted or requeued job resumes from it.
# Supervision (docs/SERVICE.md): an actor that dies is started again in its task, with its id,
# after a backoff (1, 2, 4 ... 30 s), at most DDQ_RESTARTS times; a learner that dies (not
# stopped, not a bad config) requeues the job, which resumes from the newest checkpoint, at most
# DDQ_MAX_REQUEUES times (counted in RUN/requeues).
#
#   sbatch --nodes=3 --ntasks-per-node=32 deploy/slurm/ddq-train.sbatch
#
# Settings, from the environment (sbatch passes it on; --export=ALL,DDQ_EPISODES=... works):
#   DDQ_BIN        the ddq program                 (default: build/bin/ddq under the submit dir)
#   DDQ_RUN_DIR    the run folder, on a file system every node sees (default: runs/slurm-JOBID)
#   DDQ_CONFIG     a config file for every process (default: none, the built-in defaults)
#   DDQ_DOMAIN     the DDS domain of this job       (default: the run folder's, else
#                  50 + JOBID % 100; the run's PKI is made for it)
#   DDQ_EPISODES   the episode budget               (default: the config's train.episodes)
#   DDQ_DS_PORT    the discovery server's port      (default: 11811)
#   DDQ_LEARNER_ADDR the address DDS uses on the first node (default: its host name)
#   DDQ_ACTOR_ADDR   the address DDS uses on an actor's node (default: that node's host name)
#   DDQ_PEERS      where the learner announces itself, comma-separated (default: the job's nodes)
#   DDQ_SETS       more "section.key=value" settings for every process, space-separated
#   DDQ_LEARNERS   learners in a data-parallel group (docs/SCALING.md), all on the first node,
#                  over Open MPI's shared memory; actor K feeds member K mod DDQ_LEARNERS
#                  (default: 1)
#   DDQ_RESTARTS   restarts of one actor task       (default: 5)
#   DDQ_MAX_REQUEUES requeues after learner deaths  (default: 5)
#   DDQ_ALLOW_INSECURE=1  no DDS Security: any host on the cluster network can read the run and
#                  write samples that pass every check (docs/SECURITY.md); uses the discovery
#                  server on DDQ_DS_PORT
#SBATCH --job-name=ddq-train
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=2
#SBATCH --cpus-per-task=1
#SBATCH --signal=B:TERM@120
#SBATCH --requeue
#SBATCH --output=ddq-train-%j.out
# A requeued job writes on after its first start's output, instead of over it.
#SBATCH --open-mode=append
set -euo pipefail

submit_dir=${SLURM_SUBMIT_DIR:-$PWD}
bin=${DDQ_BIN:-$submit_dir/build/bin/ddq}
run=${DDQ_RUN_DIR:-$submit_dir/runs/slurm-${SLURM_JOB_ID}}
mkdir -p "$run/logs"
# A resubmitted job into the same run folder keeps the domain its PKI was made for.
domain=${DDQ_DOMAIN:-$(cat "$run/dds_domain" 2>/dev/null || echo $((50 + SLURM_JOB_ID % 100)))}
echo "$domain" > "$run/dds_domain"
secure=$([ "${DDQ_ALLOW_INSECURE:-0}" = 1 ] && echo 0 || echo 1)
port=${DDQ_DS_PORT:-11811}
mapfile -t nodes < <(scontrol show hostnames "$SLURM_JOB_NODELIST")
first=${nodes[0]}
learner_addr=${DDQ_LEARNER_ADDR:-$first}
[ -x "$bin" ] || { echo "ddq-train: no ddq program at $bin (set DDQ_BIN)" >&2; exit 2; }

common=(--set dds.profile=cluster "dds.domain=$domain")
if [ "$secure" = 1 ]; then
  # The run's PKI, before the first srun: a CA and one identity per role, private keys 0600,
  # in a folder only the job's user can read.
  if [ ! -f "$run/pki/ca.cert.pem" ]; then
    "$bin" pki init "$run/pki" --training-domain "$domain" > "$run/logs/pki.log"
    chmod 700 "$run/pki"
  fi
  common+=("dds.security_dir=$run/pki")
  # Unicast discovery: the learner announces itself to every node of the job, an actor to the
  # learner's node.
  peers=${DDQ_PEERS:-$(IFS=,; echo "${nodes[*]}")}
  learner_sets=("dds.security_role=learner" "dds.initial_peers=$peers")
  actor_sets=("dds.security_role=actor" "dds.initial_peers=$learner_addr")
else
  common+=("dds.allow_insecure=true" "dds.discovery_server=$learner_addr:$port")
  learner_sets=()
  actor_sets=()
fi
[ -n "${DDQ_CONFIG:-}" ] && common=(--config "$DDQ_CONFIG" "${common[@]}")
# shellcheck disable=SC2206  # DDQ_SETS is a list of words by design
extra=(${DDQ_SETS:-})
[ -n "${DDQ_EPISODES:-}" ] && extra+=("train.episodes=$DDQ_EPISODES")

# The actors: every task of the job but one core's worth on the first node.
if [ "${#nodes[@]}" -gt 1 ]; then
  actor_nodes=$(( ${#nodes[@]} - 1 ))
  where=(--nodes="$actor_nodes" --relative=1)
  actors=$(( SLURM_NTASKS - SLURM_NTASKS / ${#nodes[@]} ))
else
  where=(--nodes=1 --overlap)  # beside the learner, on the one node
  actors=$(( SLURM_NTASKS > 1 ? SLURM_NTASKS - 1 : 1 ))
fi

echo "ddq-train: job $SLURM_JOB_ID, run $run, DDS domain $domain, learner on $first, $actors actors," \
  "DDS Security $([ "$secure" = 1 ] && echo "on ($run/pki)" || echo "OFF (DDQ_ALLOW_INSECURE)")"
"$bin" --version

pids=()
requeues=$(cat "$run/requeues" 2>/dev/null || echo 0)
# Each start of the job logs to files of its own: learner.log, then learner.log.1 ... after
# requeues.
suffix=""
if [ "$requeues" -gt 0 ]; then suffix=".$requeues"; fi
stop() {
  stopping=1
  echo "ddq-train: stopping (the learner writes its final checkpoint)" >&2
  [ -n "${learner:-}" ] && kill -TERM "$learner" 2>/dev/null || true
}
trap stop TERM INT

if [ "$secure" = 0 ]; then
  fast-discovery-server -i 0 -l "$learner_addr" -p "$port" > "$run/logs/discovery.log" 2>&1 &
  pids+=("$!")
fi

group=()
[ "${DDQ_LEARNERS:-1}" -gt 1 ] && group=(--group-size "$DDQ_LEARNERS")
DDQ_LOG_FILE="$run/logs/learner.log$suffix" "$bin" learner "${group[@]}" --out "$run" --resume --json \
  "${common[@]}" "dds.interfaces=$learner_addr" "${learner_sets[@]}" "${extra[@]}" \
  > "$run/logs/learner.json" &
learner=$!

# One actor per task; SLURM_PROCID is the actor id, SLURM_NTASKS the number of actors. The
# actor's DDS address is its node's, unless DDQ_ACTOR_ADDR says otherwise.
# An actor that dies is started again in its task (its log: actor-K.log, then .1, .2 ...); a
# clean exit (it heard the learner finish) or a bad config (exit code 2) ends the task.
srun "${where[@]}" --ntasks="$actors" --cpus-per-task=1 --kill-on-bad-exit=0 \
  bash -c 'addr=${DDQ_ACTOR_ADDR:-$(hostname)}; n=0; child=
           trap "[ -n \"\$child\" ] && kill -TERM \$child 2>/dev/null; wait \$child; exit 143" TERM INT
           while :; do
             log="$0/logs/actor-$SLURM_PROCID.log$([ $n -gt 0 ] && echo ".$n")"
             DDQ_LOG_FILE="$log" "$1" actor \
               --id "$SLURM_PROCID" --actors "$SLURM_NTASKS" --learners "${DDQ_LEARNERS:-1}" \
               --endpoints "$0/endpoints.json" \
               --json "${@:2}" "dds.interfaces=$addr" > "$0/logs/actor-$SLURM_PROCID.json" &
             child=$!; wait $child; rc=$?; child=
             if [ $rc -eq 0 ] || [ $rc -eq 2 ]; then exit $rc; fi
             n=$((n + 1))
             if [ $n -gt "${DDQ_RESTARTS:-5}" ]; then
               echo "ddq-train: actor $SLURM_PROCID died $n times (last: exit $rc); giving up" >&2
               exit $rc
             fi
             wait_s=$(( (1 << (n - 1)) > 30 ? 30 : (1 << (n - 1)) ))
             echo "ddq-train: actor $SLURM_PROCID exited with $rc; restarting it in $wait_s s (restart $n)" >&2
             sleep $wait_s
           done' \
  "$run" "$bin" "${common[@]}" "${actor_sets[@]}" "${extra[@]}" &
actors_step=$!

set +e
wait "$learner"
rc=$?
# A trapped signal interrupts wait: wait again for the learner's own exit.
while kill -0 "$learner" 2>/dev/null; do wait "$learner"; rc=$?; done
# A learner that died (not stopped by us, not a bad config) requeues the job: the next start
# resumes from the newest checkpoint.
if [ "$rc" -ne 0 ] && [ "$rc" -ne 2 ] && [ -z "${stopping:-}" ] &&
   [ "$requeues" -lt "${DDQ_MAX_REQUEUES:-5}" ]; then
  echo $((requeues + 1)) > "$run/requeues"
  echo "ddq-train: the learner died (exit $rc); requeueing the job ($((requeues + 1)) of" \
    "${DDQ_MAX_REQUEUES:-5}); it resumes from the newest checkpoint" >&2
  kill -TERM "$actors_step" 2>/dev/null
  wait "$actors_step"
  scontrol requeue "$SLURM_JOB_ID"
  exit 0
fi
# The actors exit once they hear that the learner has finished; give them a moment.
for _ in $(seq 1 60); do kill -0 "$actors_step" 2>/dev/null || break; sleep 1; done
kill -TERM "$actors_step" 2>/dev/null
wait "$actors_step"
if [ "${#pids[@]}" -gt 0 ]; then
  kill -TERM "${pids[@]}" 2>/dev/null
  wait "${pids[@]}" 2>/dev/null
fi
echo "ddq-train: learner exited with $rc; results in $run"
exit "$rc"

#!/bin/sh
# Open MPI's rsh agent for hosts that are network namespaces on this machine (the learner
# group's two-host test, tests/learner_group_test.cc). mpirun runs it as
#   netns_rsh_agent.sh HOST COMMAND...
# in place of ssh. DDQ_NETNS_HOSTS maps each host to its namespace and a hostname of its own,
# "198.51.100.2=ns:name ...". The command runs in that namespace, in a UTS namespace of its own
# named `name`, so that Open MPI sees a second node rather than its own host again.
host=$1
shift
for pair in $DDQ_NETNS_HOSTS; do
  if [ "${pair%%=*}" = "$host" ]; then
    target=${pair#*=}
    ns=${target%%:*}
    name=${target#*:}
    exec ip netns exec "$ns" unshare --uts sh -c "hostname '$name' && $*"
  fi
done
echo "netns_rsh_agent.sh: no namespace for host '$host' in DDQ_NETNS_HOSTS='$DDQ_NETNS_HOSTS'" >&2
exit 1

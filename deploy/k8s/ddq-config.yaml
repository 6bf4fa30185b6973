# The one config every process of the job reads (docs/DEPLOY.md): mounted at /etc/ddq.
# The learner refuses an actor with a different action set, and a checkpoint resumes only under
# the same run definition, so edit it here, once, for the whole job.
apiVersion: v1
kind: ConfigMap
metadata:
  name: ddq-config
  labels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: config}
data:
  train.yaml: |
    dds:
      profile: cluster
      domain: 42
      protection: encrypt   # docs/SECURITY.md, "Costs"; the same in every pod
      shared_memory: false
    service:
      actors: 8
      metrics_host: 0.0.0.0
      metrics_port: 9464
      actor_metrics_port: 9464
      actor_metrics_port_stride: 0   # each actor is a pod with an address of its own
    train:
      episodes: 60000

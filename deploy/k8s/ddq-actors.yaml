# The actors: an Indexed Job, one pod per actor id. JOB_COMPLETION_INDEX (0 .. completions-1)
# is the actor's --id; completions, parallelism and --actors are the same number, and the
# config's service.actors too. An actor exits 0 when the learner has finished, which completes
# its index; a pod that fails is started again under the same index. DDS Security: each pod
# has the actor identity of the Secret ddq-pki-actor (never the learner's key), and announces
# itself to the learner's pod by its stable name.
apiVersion: batch/v1
kind: Job
metadata:
  name: ddq-actors
  labels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: actor}
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 32
  template:
    metadata:
      labels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: actor}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
    spec:
      restartPolicy: OnFailure
      terminationGracePeriodSeconds: 30
      containers:
        - name: actor
          image: ddq:0.1.0
          command: ["ddq", "actor"]
          # --learners: the learner pod's --group-size (actor K feeds member K mod it).
          args: ["--id", "$(JOB_COMPLETION_INDEX)", "--actors", "8", "--learners", "1",
                 "--config", "/etc/ddq/train.yaml", "--set", "dds.interfaces=$(POD_IP)",
                 "dds.initial_peers=ddq-learner-0.ddq-learner",
                 "dds.security_dir=/etc/ddq/pki", "dds.security_role=actor"]
          env:
            - name: POD_IP
              valueFrom: {fieldRef: {fieldPath: status.podIP}}
          ports:
            - {name: metrics, containerPort: 9464, protocol: TCP}
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {memory: 1Gi}
          volumeMounts:
            - {name: config, mountPath: /etc/ddq, readOnly: true}
            - {name: pki, mountPath: /etc/ddq/pki, readOnly: true}
      volumes:
        - name: config
          configMap: {name: ddq-config}
        - name: pki
          secret: {secretName: ddq-pki-actor, defaultMode: 256}  # 0400

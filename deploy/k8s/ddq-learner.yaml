# The learner: a StatefulSet of one, so that its run folder (checkpoints, results,
# metrics.jsonl, progress.csv, curve.png) lives on a volume that outlives the pod. A new pod
# resumes from the newest good checkpoint. On deletion it gets SIGTERM and writes a final
# checkpoint within terminationGracePeriodSeconds. Metrics on :9464 (docs/OPERATIONS.md).
# DDS Security: the learner's identity and the job's CA, governance and permissions come from
# the Secret ddq-pki-learner (docs/DEPLOY.md says how to make it from `ddq pki init`). The
# learner finds the actors from their announcements (they name ddq-learner-0.ddq-learner).
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: ddq-learner
  labels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: learner}
spec:
  serviceName: ddq-learner
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: learner}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: learner}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
    spec:
      terminationGracePeriodSeconds: 300
      containers:
        - name: learner
          image: ddq:0.1.0
          command: ["ddq", "learner"]
          # A learner group of P in this pod (docs/SCALING.md): --group-size P (it starts mpirun
          # on the pod's cores, shared memory between members), a cpu request of P, and
          # --learners P in the actors' Job.
          args: ["--group-size", "1",
                 "--out", "/var/lib/ddq/run", "--resume", "--config", "/etc/ddq/train.yaml",
                 "--set", "dds.interfaces=$(POD_IP)", "dds.initial_peers=127.0.0.1",
                 "dds.security_dir=/etc/ddq/pki", "dds.security_role=learner"]
          env:
            - name: POD_IP
              valueFrom: {fieldRef: {fieldPath: status.podIP}}
            - {name: DDQ_LOG_FILE, value: /var/lib/ddq/run/logs/learner.log}
          ports:
            - {name: metrics, containerPort: 9464, protocol: TCP}
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {memory: 4Gi}
          volumeMounts:
            - {name: run, mountPath: /var/lib/ddq}
            - {name: config, mountPath: /etc/ddq, readOnly: true}
            - {name: pki, mountPath: /etc/ddq/pki, readOnly: true}
      volumes:
        - name: config
          configMap: {name: ddq-config}
        - name: pki
          secret: {secretName: ddq-pki-learner, defaultMode: 256}  # 0400
  volumeClaimTemplates:
    - metadata:
        name: run
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests: {storage: 10Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: ddq-learner
  labels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: learner}
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: learner}
  # The actors announce themselves to ddq-learner-0.ddq-learner, which resolves to the pod's
  # own address (Fast DDS answers from it) as soon as it runs.
  publishNotReadyAddresses: true
  ports:
    - {name: metrics, port: 9464, targetPort: 9464, protocol: TCP}

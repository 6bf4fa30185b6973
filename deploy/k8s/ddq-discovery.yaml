# The Fast DDS discovery server, and the Service that names it (ddq-discovery:11811). Headless,
# so the name resolves to the pod's own address: Fast DDS announces and answers from that
# address, not from a virtual service IP.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ddq-discovery
  labels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: discovery}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: discovery}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: discovery}
    spec:
      containers:
        - name: discovery
          image: ddq:0.1.0
          command: ["fast-discovery-server", "-i", "0", "-l", "$(POD_IP)", "-p", "11811"]
          env:
            - name: POD_IP
              valueFrom: {fieldRef: {fieldPath: status.podIP}}
          ports:
            - {name: discovery, containerPort: 11811, protocol: UDP}
          resources:
            requests: {cpu: 100m, memory: 64Mi}
            limits: {memory: 256Mi}
---
apiVersion: v1
kind: Service
metadata:
  name: ddq-discovery
  labels: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: discovery}
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: ddq, app.kubernetes.io/component: discovery}
  ports:
    - {name: discovery, port: 11811, targetPort: 11811, protocol: UDP}

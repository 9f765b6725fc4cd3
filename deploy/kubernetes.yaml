# sdmc-codesign on Kubernetes: replicas sharing one PostgreSQL database (not included: use the
# cluster's managed PostgreSQL). Create the Secret first:
#   kubectl create secret generic sdmc-codesign-db \
#     --from-literal=url='postgres://USER:PASSWORD@HOST:5432/DB'
#   kubectl apply -f deploy/kubernetes.yaml
# Each replica serves every route; job tasks go to whichever replica is free, and a replica that
# dies has its tasks taken over once their leases (SDMC_JOB_LEASE_MS) run out.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: sdmc-codesign
  labels: {app: sdmc-codesign}
spec:
  replicas: 3
  selector:
    matchLabels: {app: sdmc-codesign}
  template:
    metadata:
      labels: {app: sdmc-codesign}
    spec:
      # The drain (6 s, past one readiness period) plus the grace for requests in flight (12 s).
      terminationGracePeriodSeconds: 20
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      containers:
        - name: sdmc-codesign
          image: sdmc-codesign:latest
          ports:
            - {name: http, containerPort: 8080}
          env:
            - name: SDMC_DATABASE_URL
              valueFrom:
                secretKeyRef: {name: sdmc-codesign-db, key: url}
            - name: SDMC_REPLICA_ID
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
            - {name: SDMC_MAX_CONCURRENT, value: "2"}
            - {name: SDMC_JOB_WORKERS, value: "1"}
            - {name: SDMC_DRAIN_MS, value: "6000"}
            - {name: SDMC_SHUTDOWN_GRACE_MS, value: "12000"}
          resources:
            requests: {cpu: "2", memory: 256Mi}
            limits: {memory: 1Gi}
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            timeoutSeconds: 2
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            timeoutSeconds: 2
---
apiVersion: v1
kind: Service
metadata:
  name: sdmc-codesign
spec:
  selector: {app: sdmc-codesign}
  ports:
    - {name: http, port: 80, targetPort: http}

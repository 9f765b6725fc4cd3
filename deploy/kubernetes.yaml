# sdmc-codesign on Kubernetes: replicas sharing one PostgreSQL database (not included: use the
# cluster's managed PostgreSQL).
# The image: build it from the repository's Dockerfile, tag it with a version (not `latest`) and
# push it to the registry the cluster pulls from, then name that reference below:
#   docker build -t REGISTRY/sdmc-codesign:0.1.0 . && docker push REGISTRY/sdmc-codesign:0.1.0
# (`REGISTRY` is the cluster's own registry; a cluster that runs locally built images, such as
# kind after `kind load docker-image sdmc-codesign:0.1.0`, uses the file as it is.)
# Create the Secret first:
#   kubectl create secret generic sdmc-codesign-db \
#     --from-literal=url='postgres://USER:PASSWORD@HOST:5432/DB'
#   kubectl apply -f deploy/kubernetes.yaml
# Each pod runs as the image's non-root user on a read-only root file system, without privilege
# escalation or capabilities; /data (SDMC_DATA_DIR) is the one writable path, an emptyDir: the
# jobs live in PostgreSQL, and a single replica without SDMC_DATABASE_URL keeps its SQLite file
# there (mount a PersistentVolumeClaim instead to keep it across restarts).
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
        runAsGroup: 10001
        # The data volume belongs to the image's group, so the non-root user can write it.
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: sdmc-codesign
          image: sdmc-codesign:0.1.0
          # A versioned tag: pulled once per node; a new version is a new tag.
          imagePullPolicy: IfNotPresent
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            privileged: false
            capabilities: {drop: [ALL]}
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
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          emptyDir: {sizeLimit: 1Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: sdmc-codesign
spec:
  selector: {app: sdmc-codesign}
  ports:
    - {name: http, port: 80, targetPort: http}

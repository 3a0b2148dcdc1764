# Facing on Kubernetes: kubectl apply -f docker/k8s/
apiVersion: apps/v1
kind: Deployment
metadata:
  name: facing
  labels:
    app.kubernetes.io/name: facing
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: facing
  template:
    metadata:
      labels:
        app.kubernetes.io/name: facing
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      terminationGracePeriodSeconds: 30
      containers:
        - name: facing
          image: facing:latest
          imagePullPolicy: IfNotPresent
          ports:
            - name: http
              containerPort: 8000
          env:
            - name: FACING_SERVER__LOG_FORMAT
              value: json
            - name: FACING_STREAM__MAX_STREAMS
              value: "4"
            # ONNX Runtime's threads follow the CPU limit (2): a call alone gets both, calls at once one each.
            # The memory bound (docs/limits.md) within the 1 GiB limit: about 325 MiB idle, 200 MiB
            # per frame slot, three copies of a body per request in flight, two bytes a stored map cell
            # and the planner's cache: 325 + 2 × 200 + 16 × 3 × 4 + 32 + 64 = 1013 MiB
            # (tests/docker/test_dockerfile.py computes it from these values).
            # MAX_CONNECTIONS counts requests that have arrived, not sockets, and the probes' routes are
            # exempt: idle or slow sockets can neither fill it nor fail a probe; they are closed when their
            # headers are 10 s late or their body 30 s (408), or after 5 s idle between requests.
            - name: FACING_LIMITS__MAX_CONCURRENT_FRAMES
              value: "2"
            - name: FACING_LIMITS__MAX_CONNECTIONS
              value: "16"
            - name: FACING_LIMITS__MAX_REQUEST_BYTES
              value: "4194304"
            - name: FACING_LIMITS__HEADER_TIMEOUT_S
              value: "10"
            - name: FACING_LIMITS__BODY_TIMEOUT_S
              value: "30"  # a 4 MiB body needs 1.1 Mbit/s
            - name: FACING_LIMITS__KEEP_ALIVE_TIMEOUT_S
              value: "5"
            - name: FACING_PLANNER__MAX_STORED_CELLS
              value: "16777216"  # one 4096 × 4096 map, or several smaller: 32 MiB
            - name: FACING_PLANNER__GRID_CACHE_BYTES
              value: "67108864"  # the regions of one such map at one robot radius
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 1Gi
          # Ready once the model is loaded and warmed up; alive while the process answers.
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            initialDelaySeconds: 5
            periodSeconds: 5
            failureThreshold: 3
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            timeoutSeconds: 2  # /healthz takes no slot: it answers while every request slot is taken
            initialDelaySeconds: 15
            periodSeconds: 10
            failureThreshold: 3
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp  # large multipart uploads spool here
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi

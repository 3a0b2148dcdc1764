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
            # The memory bound (docs/limits.md) within the 1 GiB limit: about 325 MiB idle, 150 MiB
            # per frame in flight, three copies of a body per open connection: 325 + 2 × 150 + 16 × 3 × 4 MiB.
            - name: FACING_LIMITS__MAX_CONCURRENT_FRAMES
              value: "2"
            - name: FACING_LIMITS__MAX_CONNECTIONS
              value: "16"
            - name: FACING_LIMITS__MAX_REQUEST_BYTES
              value: "4194304"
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

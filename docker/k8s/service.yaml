# WebSocket streams hold state (tracks, the latest frame) in one pod: a client must stay on it,
# so the Service keeps each client IP on the pod it first reached.
apiVersion: v1
kind: Service
metadata:
  name: facing
  labels:
    app.kubernetes.io/name: facing
spec:
  selector:
    app.kubernetes.io/name: facing
  ports:
    - name: http
      port: 80
      targetPort: http
  sessionAffinity: ClientIP
  sessionAffinityConfig:
    clientIP:
      timeoutSeconds: 3600

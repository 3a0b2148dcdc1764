# CPU is what a frame costs (detection dominates): scale on it.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: facing
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: facing
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300

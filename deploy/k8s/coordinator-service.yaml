# Headless: the name perch-coordinator resolves to the coordinator pod's IP (DDS peers
# must reach the pod itself; a ClusterIP would NAT discovery traffic). Published before the
# pod is ready, so workers starting first can resolve it and wait for the coordinator.
apiVersion: v1
kind: Service
metadata:
  name: perch-coordinator
  labels:
    app.kubernetes.io/name: perch-coordinator
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: perch-coordinator
  ports:
    - name: metrics
      port: 9464
      targetPort: metrics

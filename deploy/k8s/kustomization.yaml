# Perch on Kubernetes: `kubectl apply -k deploy/k8s` (namespace: set one below or pass -n).
# One coordinator (StatefulSet, database on a PersistentVolumeClaim, headless Service) and
# workers (Deployment: `kubectl scale deployment/perch-worker --replicas=N`).
# Clusters carry no multicast: every Cyclone config here discovers by unicast, workers
# naming the coordinator's headless Service as their peer.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: perch
    includeSelectors: false
resources:
  - cyclonedds-configmaps.yaml
  - coordinator-service.yaml
  - coordinator-statefulset.yaml
  - worker-deployment.yaml
images:
  - name: perch
    newName: perch
    newTag: latest

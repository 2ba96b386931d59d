# Exactly one coordinator: the database is the single source of truth, on its own
# PersistentVolumeClaim (volumeClaimTemplates keep it across pod restarts and moves).
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: perch-coordinator
  labels:
    app.kubernetes.io/name: perch-coordinator
spec:
  serviceName: perch-coordinator
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: perch-coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: perch-coordinator
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
      terminationGracePeriodSeconds: 15
      containers:
        - name: coordinator
          image: perch
          env:
            - name: PERCH_ROLE
              value: coordinator
            - name: PERCH_DDS_DOMAIN
              value: "0"
            - name: PERCH_DDS_CONFIG
              value: /etc/perch/cyclonedds.xml
            - name: PERCH_DB
              value: /var/lib/perch/perch.sqlite
            - name: PERCH_METRICS_PORT
              value: "9464"
            - name: PERCH_METRICS_ADDRESS
              value: 0.0.0.0
            - name: PERCH_LOG_JSON
              value: "1"
            # The REST API and dashboard on the pod's 127.0.0.1 only (no Service port):
            #   kubectl port-forward statefulset/perch-coordinator 8765
            # then http://127.0.0.1:8765/. The token is beside the database on the volume:
            #   kubectl exec perch-coordinator-0 -- cat /var/lib/perch/perch.sqlite.api-token
            - name: PERCH_API_PORT
              value: "8765"
            - name: PERCH_API_ADDRESS
              value: 127.0.0.1
          ports:
            - name: metrics
              containerPort: 9464
          # /healthz is 200 while the database accepts writes, 503 otherwise (full disk,
          # read-only volume): not ready then, and restarted if it stays so.
          readinessProbe:
            httpGet:
              path: /healthz
              port: metrics
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /healthz
              port: metrics
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 6
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: data
              mountPath: /var/lib/perch
            - name: cyclonedds
              mountPath: /etc/perch/cyclonedds.xml
              subPath: cyclonedds.xml
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: cyclonedds
          configMap:
            name: perch-cyclonedds-coordinator
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 5Gi

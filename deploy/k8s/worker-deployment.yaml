# Workers are stateless and interchangeable: scale with
#   kubectl scale deployment/perch-worker --replicas=N
# A worker that dies has its jobs re-issued by the coordinator (service/PROTOCOL.md).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: perch-worker
  labels:
    app.kubernetes.io/name: perch-worker
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: perch-worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: perch-worker
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      terminationGracePeriodSeconds: 10
      containers:
        - name: worker
          image: perch
          env:
            - name: PERCH_ROLE
              value: worker
            - name: PERCH_DDS_DOMAIN
              value: "0"
            - name: PERCH_DDS_CONFIG
              value: /etc/perch/cyclonedds.xml
            # Must equal the peer in the perch-cyclonedds-worker ConfigMap: the entrypoint
            # waits until it resolves (Cyclone resolves peer names once, at start) and the
            # liveness probe restarts a worker whose coordinator moved to another IP.
            - name: PERCH_PEERS
              value: perch-coordinator
            - name: PERCH_WAIT_FOR_PEERS
              value: "300"
            - name: PERCH_THREADS
              valueFrom:
                resourceFieldRef:
                  resource: requests.cpu
                  divisor: "1"
            - name: PERCH_WORKER_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: PERCH_LOG_JSON
              value: "1"
          livenessProbe:
            exec:
              command: ["/usr/local/bin/perch-peer-check"]
            initialDelaySeconds: 30
            periodSeconds: 30
            failureThreshold: 2
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: cyclonedds
              mountPath: /etc/perch/cyclonedds.xml
              subPath: cyclonedds.xml
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: cyclonedds
          configMap:
            name: perch-cyclonedds-worker
        - name: tmp
          emptyDir: {}

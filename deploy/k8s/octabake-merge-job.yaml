# The merge: writes /work/out/bake.osplat once every tile is done. Kubernetes Jobs have
# no dependencies: apply it after `kubectl wait --for=condition=complete
# job/octabake-tiles` (README.md). Started early it fails, naming the missing tiles,
# and writes nothing.
apiVersion: batch/v1
kind: Job
metadata:
  name: octabake-merge
  labels:
    app.kubernetes.io/name: octabake
    app.kubernetes.io/component: merge
spec:
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: octabake
        app.kubernetes.io/component: merge
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.invalid/octasplat/octabake:0.1.0 # an image with octabake on PATH
          command: ["sh", "-c"]
          args:
            - mkdir -p /work/out && octabake merge --work /work/bake -o /work/out/bake.osplat
          resources:
            requests: {cpu: "1", memory: 4Gi}
            limits: {cpu: "1", memory: 4Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: octabake-work}

# The counting pass: writes /work/bake/manifest.json and prints `tiles N` as its
# last line (kubectl logs job/octabake-plan | tail -n 1). N fills in the tiles Job
# (see README.md: fill.sh).
apiVersion: batch/v1
kind: Job
metadata:
  name: octabake-plan
  labels:
    app.kubernetes.io/name: octabake
    app.kubernetes.io/component: plan
spec:
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: octabake
        app.kubernetes.io/component: plan
    spec:
      restartPolicy: Never
      containers:
        - name: plan
          image: registry.example.invalid/octasplat/octabake:0.1.0 # an image with octabake on PATH
          command: ["sh", "-c"]
          args:
            - octabake plan /work/inputs/* --work /work/bake --memory "$OCTABAKE_MEMORY"
          env:
            - name: OCTABAKE_MEMORY # the peak of one octabake process (it sizes the tiles); the tile Pods' limit must exceed it
              value: "16G"
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {cpu: "1", memory: 2Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: octabake-work}

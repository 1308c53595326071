# The tiles: an Indexed Job with one completion per task; task JOB_COMPLETION_INDEX
# bakes tiles task*TILES_PER_TASK .. min(N, (task+1)*TILES_PER_TASK)-1. The lines
# marked `fill:` are set by fill.sh from the plan's N (README.md).
apiVersion: batch/v1
kind: Job
metadata:
  name: octabake-tiles
  labels:
    app.kubernetes.io/name: octabake
    app.kubernetes.io/component: tiles
spec:
  completionMode: Indexed
  completions: 8 # fill: tasks = ceil(N / TILES_PER_TASK)
  parallelism: 8 # fill: parallelism, most Pods at once
  # Retry a failed index on its own (Kubernetes >= 1.29, beta; GA in 1.33): a failed
  # tile Pod is replaced, the other indexes go on. `octabake tile` skips finished tiles
  # and writes atomically, so a retry redoes only the unfinished ones.
  backoffLimitPerIndex: 2
  maxFailedIndexes: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: octabake
        app.kubernetes.io/component: tiles
    spec:
      restartPolicy: Never
      containers:
        - name: tile
          image: registry.example.invalid/octasplat/octabake:0.1.0 # an image with octabake on PATH
          command: ["sh", "-c"]
          args:
            - |
              set -eu
              task=$JOB_COMPLETION_INDEX
              first=$((task * TILES_PER_TASK))
              end=$(((task + 1) * TILES_PER_TASK))
              [ "$end" -le "$OCTABAKE_TILES" ] || end=$OCTABAKE_TILES
              i=$first
              while [ "$i" -lt "$end" ]; do
                echo "task $task: tile $i"
                octabake tile --work /work/bake --index "$i" --threads "$OCTABAKE_THREADS"
                i=$((i + 1))
              done
          env:
            - name: OCTABAKE_TILES # fill: N, the plan's tile count
              value: "8"
            - name: TILES_PER_TASK # fill: tiles per task
              value: "1"
            - name: OCTABAKE_THREADS
              valueFrom:
                resourceFieldRef: {resource: limits.cpu}
          resources:
            # Memory per task: above the plan's --memory (the budget of one tile) plus
            # headroom; tiles of one task run one after the other, so it does not add up.
            requests: {cpu: "4", memory: 20Gi}
            limits: {cpu: "4", memory: 20Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: octabake-work}

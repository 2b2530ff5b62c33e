# A partitioned `pigeon collect` as a Kubernetes Indexed Job: one pod per
# piece, JOB_COMPLETION_INDEX as the piece index (docs/scale.md).
#
#   kubectl apply -f integrations/k8s/pigeon-collect-job.yaml
#   kubectl wait --for=condition=complete job/pigeon-collect --timeout=24h
#   kubectl apply -f integrations/k8s/pigeon-merge-job.yaml
#
# The pieces land in $PIGEON_OUT/pieces/piece-IIIII-of-KKKKK on a volume
# every pod mounts (ReadWriteMany), the same layout as the Ray launcher, so
# the merge job (or `pigeon collect merge` anywhere) joins them. A pod that
# is evicted or fails is started again for its index (backoffLimitPerIndex)
# and goes on from the piece's last finished shard (--resume); the
# directory lock keeps two pods from writing one piece.
#
# Keep PIGEON_PIECES equal to `completions`.
apiVersion: batch/v1
kind: Job
metadata:
  name: pigeon-collect
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3
  maxFailedIndexes: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: collect
          # An image with the pigeon binary on PATH (e.g. built from this
          # repository with `cargo build --release --locked`).
          image: registry.example.org/pigeon:latest
          env:
            - name: PIGEON_RECIPE
              value: /data/recipes/pigeon-30k.toml
            - name: PIGEON_OUT
              value: /data/corpus-30k
            - name: PIGEON_PIECES
              value: "16"
            - name: PIGEON_THREADS
              value: "2"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec pigeon collect
              --recipe "$PIGEON_RECIPE"
              --out "$PIGEON_OUT/pieces/$(printf 'piece-%05d-of-%05d' "$JOB_COMPLETION_INDEX" "$PIGEON_PIECES")"
              --shard-index "$JOB_COMPLETION_INDEX"
              --shard-count "$PIGEON_PIECES"
              --resume
              --threads "$PIGEON_THREADS"
              --progress jsonl
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 4Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: pigeon-data

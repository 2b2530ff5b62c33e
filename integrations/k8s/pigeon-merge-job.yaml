# Join the pieces of integrations/k8s/pigeon-collect-job.yaml into
# $PIGEON_OUT/corpus, the corpus a trainer loads, and validate it. Run it
# after the collect job is complete (docs/scale.md). Keep PIGEON_OUT and
# PIGEON_PIECES as in the collect job.
apiVersion: batch/v1
kind: Job
metadata:
  name: pigeon-merge
spec:
  completions: 1
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.org/pigeon:latest
          env:
            - name: PIGEON_OUT
              value: /data/corpus-30k
            - name: PIGEON_PIECES
              value: "16"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              set -e;
              pieces=$(i=0; while [ "$i" -lt "$PIGEON_PIECES" ]; do
              printf '%s/pieces/piece-%05d-of-%05d ' "$PIGEON_OUT" "$i" "$PIGEON_PIECES"; i=$((i + 1)); done);
              rm -rf "$PIGEON_OUT/corpus.partial";
              pigeon collect merge $pieces --out "$PIGEON_OUT/corpus.partial";
              pigeon validate "$PIGEON_OUT/corpus.partial";
              mv "$PIGEON_OUT/corpus.partial" "$PIGEON_OUT/corpus"
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: pigeon-data

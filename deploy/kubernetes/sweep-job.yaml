# The sweep as an Indexed Job: pod k runs slice k of 8 (JOB_COMPLETION_INDEX, set by the Job
# controller; the count from TWINPICK_SHARDS) into /results/shard-k. Keep `completions`,
# `parallelism` and TWINPICK_SHARDS equal. Then run merge-job.yaml.
#   kubectl apply -f results-volume.yaml -f sweep-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/twinpick-sweep
apiVersion: batch/v1
kind: Job
metadata:
  name: twinpick-sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: twinpick:latest
          command: ["twinpick"]
          args:
            - sweep
            - /opt/twinpick/scenarios/trials_50.toml
            - /opt/twinpick/scenarios/moving_belt.toml
            - --seeds
            - "100"
            - --jobs
            - "2"
            - --shard
            - auto
            - --out
            - /results/shard-$(JOB_COMPLETION_INDEX)
          env:
            - name: TWINPICK_SHARDS
              value: "8"
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: twinpick-results

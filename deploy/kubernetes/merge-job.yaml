# After the sweep's Job completes: the slices joined into /results/all/sweep.md and sweep.json.
#   kubectl apply -f merge-job.yaml && kubectl logs -f job/twinpick-sweep-merge
apiVersion: batch/v1
kind: Job
metadata:
  name: twinpick-sweep-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: twinpick:latest
          command: ["twinpick"]
          args:
            - sweep
            - merge
            - /results/shard-0
            - /results/shard-1
            - /results/shard-2
            - /results/shard-3
            - /results/shard-4
            - /results/shard-5
            - /results/shard-6
            - /results/shard-7
            - --out
            - /results/all
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: twinpick-results

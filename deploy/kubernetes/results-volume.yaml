# Where every slice writes its sweep folder and the merge step reads them: one volume that all
# the Job's pods mount at once (ReadWriteMany: NFS, CephFS, a cloud file store).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: twinpick-results
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi

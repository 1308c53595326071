# The work directory of the bake, shared by the plan, every tile Pod and the merge:
# a ReadWriteMany volume (NFS, CephFS, EFS, Filestore, ...). Every artefact octabake
# writes there is written to a temporary name and renamed, so Pods on different
# nodes never see a half-written tile. Put the inputs on it too (under /work/inputs).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: octabake-work
  labels:
    app.kubernetes.io/name: octabake
spec:
  accessModes: ["ReadWriteMany"]
  # storageClassName: nfs-client   # a class of your cluster that offers ReadWriteMany
  resources:
    requests:
      storage: 200Gi

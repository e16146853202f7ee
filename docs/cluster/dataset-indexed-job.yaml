# Build an ssi-rom dataset on Kubernetes: an Indexed Job, one pod per shard, all writing into
# one ReadWriteMany volume. Kubernetes sets JOB_COMPLETION_INDEX (0-based) in every pod.
#
#   kubectl create configmap ssi-rom-cases --from-file=cases.toml --from-file=model.toml
#   kubectl apply -f docs/cluster/dataset-indexed-job.yaml
#
# The last pod to finish writes manifest.json. A failed pod is retried (backoffLimitPerIndex)
# and skips the cases its shard already completed. Keep `completions` and SHARDS equal.
apiVersion: batch/v1
kind: Job
metadata:
  name: ssi-rom-dataset
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: fom-sim
          image: registry.example.invalid/ssi-rom/fom-sim:latest   # an image with fom-sim on PATH
          env:
            - name: SHARDS
              value: "16"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec fom-sim dataset
              --cases /config/cases.toml
              --model /config/model.toml
              --out /data/dataset
              --jobs 2
              --shard "${JOB_COMPLETION_INDEX}/${SHARDS}"
              --quiet
          resources:
            requests: { cpu: "2", memory: 2Gi }
            limits: { cpu: "2", memory: 2Gi }
          volumeMounts:
            - { name: config, mountPath: /config, readOnly: true }
            - { name: data, mountPath: /data }
      volumes:
        - name: config
          configMap: { name: ssi-rom-cases }
        - name: data
          persistentVolumeClaim: { claimName: ssi-rom-data }   # ReadWriteMany

# A wlppm study as a Kubernetes Indexed Job: pod i runs shard i of N (`wlppm run --shard N`
# takes i from JOB_COMPLETION_INDEX, which Kubernetes sets in Indexed mode), every pod writes
# into one shared results volume, and `wlppm merge` joins the shards into the same tables and
# summary.json as a single-process run, byte for byte.
#
#   kubectl create configmap wlppm-study --from-file=study.toml=studies/minor_road.toml
#   kubectl apply -f deploy/k8s/wlppm-indexed-job.yaml
#   kubectl wait --for=condition=complete job/wlppm-study --timeout=24h
#   kubectl run wlppm-merge --rm -i --restart=Never --image=REGISTRY/wlppm:0.1.0 \
#     --overrides='{"spec":{"volumes":[{"name":"results","persistentVolumeClaim":{"claimName":"wlppm-results"}}],
#       "containers":[{"name":"wlppm-merge","image":"REGISTRY/wlppm:0.1.0","args":["merge","/results/study","--no-report"],
#       "volumeMounts":[{"name":"results","mountPath":"/results"}]}]}}'
#
# Keep `completions` and the N of `--shard N` equal. The results volume must be mountable by
# every pod at once (ReadWriteMany: NFS, CephFS, EFS, Filestore…); shards own disjoint part
# files and separate manifests, so they never write the same file. A pod may be evicted,
# preempted or killed at any moment: parts are written atomically, and the retried pod resumes
# its shard (`--resume`), keeping finished groups. Exit code 2 means bad input, a runtime error
# or failed realizations (listed in the pod log, recorded with status "error"; a retry retries
# them). Replace REGISTRY/wlppm:0.1.0 by an image holding the wlppm binary as its entrypoint.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: wlppm-results
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: wlppm-study
  labels:
    app.kubernetes.io/name: wlppm
spec:
  completionMode: Indexed
  completions: 8            # = N of --shard N below
  parallelism: 8
  backoffLimit: 16          # retries over all pods (each retry resumes its shard)
  podFailurePolicy:
    rules:
      # Evictions and preemptions do not count against backoffLimit.
      - action: Ignore
        onPodConditions:
          - type: DisruptionTarget
  template:
    metadata:
      labels:
        app.kubernetes.io/name: wlppm
    spec:
      restartPolicy: Never
      containers:
        - name: wlppm
          image: REGISTRY/wlppm:0.1.0
          args:
            - run
            - /study/study.toml
            - --out
            - /results/study
            - --shard
            - "8"           # = completions; the index comes from JOB_COMPLETION_INDEX
            - --resume
            - --threads
            - "2"           # = the CPU request
            - --no-report
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: study
              mountPath: /study
              readOnly: true
            - name: results
              mountPath: /results
      volumes:
        - name: study
          configMap:
            name: wlppm-study
        - name: results
          persistentVolumeClaim:
            claimName: wlppm-results

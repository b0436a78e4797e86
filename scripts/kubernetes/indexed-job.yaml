# A praxis run as a Kubernetes Indexed Job: one pod per shard (JOB_COMPLETION_INDEX), every pod writing under one
# run directory on a shared volume, then `praxis merge` (the merge Job below, or by hand).
#
#   kubectl apply -f scripts/kubernetes/indexed-job.yaml
#   kubectl wait --for=condition=complete job/praxis-shards --timeout=24h && kubectl apply -f merge-job.yaml
#
# Exit codes the pod failure policy acts on: 0 complete; 3 worth retrying (model server down, simulator crash,
# errored episodes): counted against backoffLimitPerIndex, and the retried pod resumes its shard; 2 not worth
# retrying (bad arguments, a pack or settings that do not match the run directory): the index fails at once.
apiVersion: batch/v1
kind: Job
metadata:
  name: praxis-shards
spec:
  completionMode: Indexed
  completions: 16          # shards: PRAXIS_NUM_SHARDS must be the same number
  parallelism: 8           # shards at once; give each CONCURRENCY = the server's batch / parallelism
  backoffLimitPerIndex: 3  # retries per shard
  maxFailedIndexes: 4
  podFailurePolicy:
    rules:
      - action: FailIndex  # not worth retrying: fail this shard now
        onExitCodes:
          containerName: praxis
          operator: In
          values: [2]
      - action: Count      # worth retrying: counts against backoffLimitPerIndex
        onExitCodes:
          containerName: praxis
          operator: In
          values: [3]
      - action: Ignore     # evicted or preempted: retried without counting
        onPodConditions:
          - type: DisruptionTarget
            status: "True"
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: praxis
          image: registry.example/praxis:latest
          args: ["run", "/packs/calls-mini.jsonl", "--shard", "auto", "--out", "/runs/ckpt-7",
                 "--model-url", "http://vllm.inference.svc:8000/v1", "--model", "capek-0.5", "--concurrency", "32"]
          env:
            - name: PRAXIS_NUM_SHARDS
              value: "16"
          resources:
            requests: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: runs, mountPath: /runs}
            - {name: packs, mountPath: /packs, readOnly: true}
      volumes:
        - name: runs
          persistentVolumeClaim: {claimName: praxis-runs}   # ReadWriteMany: every pod writes its own shard folder
        - name: packs
          configMap: {name: praxis-packs}

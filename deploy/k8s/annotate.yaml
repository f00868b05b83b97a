# The paper's dataset annotation (section 4.1) as a Kubernetes Indexed Job: each of the
# `completions` pods makes its shard of the stimulus grid (`tmqa dataset --shards N`, the
# shard taken from JOB_COMPLETION_INDEX) and scores it; a restarted pod keeps its index and
# resumes where it stopped. Kubernetes has no job-to-job dependency, so the merge is a
# second Job, applied once the first is complete:
#
#   kubectl apply -f deploy/k8s/annotate.yaml -l tmqa-step=annotate
#   kubectl wait --for=condition=complete --timeout=48h job/tmqa-annotate
#   kubectl apply -f deploy/k8s/annotate.yaml -l tmqa-step=merge
#
# Needs: an image with tmqa on PATH and Vulkan (libvulkan1 mesa-vulkan-drivers; Lavapipe
# renders on the CPU), and a ReadWriteMany volume `tmqa-data` holding the sources under
# /data/sources; the dataset is written to /data/root. Keep TMQA_SHARDS equal to
# `completions` and `parallelism` at most that.
apiVersion: batch/v1
kind: Job
metadata:
  name: tmqa-annotate
  labels:
    tmqa-step: annotate
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 16
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: shard
          image: tmqa:latest
          env:
            - name: TMQA_SHARDS
              value: "4"
            - name: TMQA_SOURCES
              value: "bust=/data/sources/bust.obj vase=/data/sources/vase.glb"
            # `tmqa dataset` level options for a sub-grid; empty: the paper's 6250 per source
            - name: TMQA_GRID
              value: ""
            # extra `tmqa score` options; empty: the default model, main view
            - name: TMQA_SCORE
              value: ""
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              tag=""
              [ "$TMQA_SHARDS" -eq 1 ] || tag="_shard${JOB_COMPLETION_INDEX}of${TMQA_SHARDS}"
              tmqa dataset $TMQA_SOURCES -o /data/root $TMQA_GRID --shards "$TMQA_SHARDS"
              # the shard's own manifest is scored whole
              tmqa score --manifest "/data/root/manifest${tag}.csv" --shard 0/1 $TMQA_SCORE
          resources:
            requests:
              cpu: "1"
              memory: 4Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: tmqa-data
---
apiVersion: batch/v1
kind: Job
metadata:
  name: tmqa-merge
  labels:
    tmqa-step: merge
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: tmqa:latest
          command: ["tmqa", "merge", "/data/root"]
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: tmqa-data

# The run's configuration, read by the learner and by every actor (actors
# refuse to start when their copy differs from the learner's). Edit here, not
# in the pods.
apiVersion: v1
kind: ConfigMap
metadata:
  name: dehp-run-config
  labels:
    app.kubernetes.io/name: dehp
data:
  task.textproto: |
    # TaskConfig: point_insert with the post and a 2 mm-clearance hole.
    name: "point_insert"
    point_insert { obstacle: true clearance_mm: 2.0 }
  train.textproto: |
    # TrainConfig: configs/point_insert_train.textproto. envs x steps_per_env
    # is per actor: every actor replica adds 32 x 64 env steps per iteration.
    head { hidden_dims: [256, 256] }
    critic { hidden_dims: [256, 256] atoms: 201 v_min: 0 v_max: 1 }
    ppo {
      gamma: 0.99
      gae_lambda: 0.95
      clip_epsilon: 0.1
      epochs: 5
      minibatch_size: 256
      head_learning_rate: 1e-3
      critic_learning_rate: 1e-3
      entropy_coef: 0.0
      critic_warmup_iterations: 3
    }
    envs: 32
    steps_per_env: 64
    iterations: 200
    eval_every: 50
    eval_episodes: 200
    checkpoint_every: 5
    keep_checkpoints: 3
    seed: 1

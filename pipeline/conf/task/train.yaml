# Train `algo` on `env.map` with `variant`, then evaluate the policy zero-shot (train.eval_maps).
name: train
_target_: pipeline.train.train_task

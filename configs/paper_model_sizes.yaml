# The paper's world-model sizes (§3.2: transition net 16-16-5x2, reward net 16-16-1), in the
# closest form that fits a 30-float state: one hidden layer of 16 neurons. Use with
#   ddq study --config configs/paper.yaml --set learner.model_layers=1 learner.model_hidden=16
# or load this file instead of paper.yaml.
learner:
  model_layers: 1
  model_hidden: 16

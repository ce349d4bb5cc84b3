"""The world the agent acts in: the tasks (Gymnasium envs) and the simulated
users who watch it, make faces and press."""

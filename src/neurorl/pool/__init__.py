"""The billiards (pool) task: shot physics, simulated participants, recordings and the MDP.

Modules: :mod:`~neurorl.pool.table` (table geometry, ball constants, layouts),
:mod:`~neurorl.pool.events` (the event-driven engine), :mod:`~neurorl.pool.shots` (the shot API:
strike, shoot, execute_action), :mod:`~neurorl.pool.participants` (the visuomotor-rotation study
protocol and learners), :mod:`~neurorl.pool.dataset` (the
versioned Parquet recording layout and its validating loader), :mod:`~neurorl.pool.mdp` (hitting
time, windows, states, actions and the offline dataset), :mod:`~neurorl.pool.analysis` and
:mod:`~neurorl.pool.env` (a one-shot Gymnasium environment over the engine).
"""

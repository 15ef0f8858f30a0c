"""Trial-level plant protocol: a campaign drives a plant (a rig, or the simulator as its twin) in another process.

ILC rigs run their real-time loop (PD feedback at 1 kHz) on their own controller; between trials they take the
reference and the feedforward and return the recorded trial. So the unit of exchange is one trial:

    campaign                                        plant (python -m ilcframe.plant serve, or a lab's rig)
    inputs = experiment.plant_inputs(memory, k)  -> check against limits, execute trial k with the trial seed
    record = experiment.evaluate(memory, k, ...) <- time-first signals, camera frames, info (fault, counts)

Modules: :mod:`contract` (the ``Plant`` an experiment implements, the input checks), :mod:`codec` (the wire
format: a JSON header and raw array buffers in ZeroMQ multipart frames), :mod:`client`, :mod:`server`,
:mod:`remote` (the experiment whose plant is remote). The schema is specified in ``docs/plant_protocol.md``.
"""

"""What a trial worker needs before its first trial, loaded once by the local executor's fork
server (`executors.worker_context`): the trial code, and numba's compiler set up by one call of
a compiled function. Each worker forked from the server starts with both, where a fresh
interpreter would spend about 1.5 s importing and 1 s setting up numba at its first compiled call.
"""

from harness.experiment import batch  # noqa: F401  (the trial code, as a worker runs it)
from harness.sim.kernel import warm

warm()

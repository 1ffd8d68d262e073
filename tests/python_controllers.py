"""Python controllers for tests/test_api.py (importable by "module:attribute", as replay needs)."""
import numpy as np

K_BENCH = np.array([-2066.184720815392, -77.62363594805369])   # the paper's SOF gain on (x1, x2)


def bench_sof():
    """The paper's static output feedback as a Python law: u = K y."""
    return lambda t, y: K_BENCH @ y


def saturated_bench_sof(limit=5.0):
    """The same gain, its command clipped to +-limit N, with a sample counter as its own state."""
    def make():
        calls = [0]

        def law(t, y):
            calls[0] += 1
            return np.clip(K_BENCH @ y, -limit, limit)
        return law
    return make


saturated = saturated_bench_sof()

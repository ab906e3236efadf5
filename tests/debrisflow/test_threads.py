"""Small flows step on one thread (debrisflow._jit.threads_for): the count is set for the calling thread only and
restored however the block ends."""

import threading

import numba
import pytest

from debrisflow._jit import SERIAL_BELOW, threads_for


def test_small_flows_take_one_thread_large_ones_all_and_the_setting_comes_back():
    before = numba.get_num_threads()
    with threads_for(SERIAL_BELOW - 1):
        assert numba.get_num_threads() == 1
        seen = []
        other = threading.Thread(target=lambda: seen.append(numba.get_num_threads()))
        other.start()
        other.join()
        assert seen == [numba.config.NUMBA_NUM_THREADS]  # a scenario in another thread keeps its own
    assert numba.get_num_threads() == before
    with threads_for(SERIAL_BELOW):
        assert numba.get_num_threads() == before
    with pytest.raises(KeyboardInterrupt):
        with threads_for(10):
            raise KeyboardInterrupt
    assert numba.get_num_threads() == before

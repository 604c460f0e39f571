"""meshcap.core.jobs: worker-thread jobs report progress, finish, fail and cancel cleanly."""

import threading

from meshcap.core.jobs import Job, describe


def test_job_returns_its_result_and_last_progress():
    def work(progress):
        for i in range(5):
            assert progress("flow", "cam03", i, (i + 1) / 5)
        return 42

    job = Job(work).start()
    assert job.join(5) == Job.DONE
    assert job.result == 42
    assert job.snapshot() == (Job.DONE, "flow", "cam03", 4, 1.0)


def test_cancel_makes_progress_answer_false_and_ends_cancelled():
    started, answered = threading.Event(), []

    def work(progress):
        started.set()
        while progress("track", "", 0, 0.5):
            pass
        answered.append(False)
        raise RuntimeError("cancelled by the callback")  # what the core does: raise

    job = Job(work).start()
    assert started.wait(5)
    job.cancel()
    assert job.join(5) == Job.CANCELLED
    assert answered == [False]
    assert isinstance(job.error, RuntimeError)


def test_failure_keeps_the_error_for_the_main_thread():
    def work(progress):
        raise ValueError("cam02 frame 7: unreadable image")

    job = Job(work).start()
    assert job.join(5) == Job.FAILED
    assert str(job.error) == "cam02 frame 7: unreadable image"


def test_fraction_is_clamped_and_described():
    job = Job(lambda progress: None)
    job.progress("deform", "", 12, 1.7)
    assert job.snapshot()[4] == 1.0
    job.progress({"stage": "flow", "camera": "cam02", "frame": 3, "fraction": 0.5})
    assert job.snapshot()[1:] == ("flow", "cam02", 3, 0.5)
    assert describe("flow", "cam01", 3, 0.25) == "MeshCap: flow · camera cam01 · frame 3 (25%)"
    assert describe("select", "", -1, 0.0) == "MeshCap: select (0%)"

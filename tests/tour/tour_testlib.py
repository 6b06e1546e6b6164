"""What the tour tests run by CTest (test_tour_dates.py, test_tour_pluto.py, test_tour_oem.py,
test_tour_window.py) share: a list of failed checks that goes on past the first, so one run reports
every disagreement, and the exit code CTest reads."""


class Checks:
    """Call it with a condition and the message to print when it fails."""

    def __init__(self):
        self.failures = []

    def __call__(self, ok, message):
        if not ok:
            self.failures.append(message)
            print("FAIL:", message)

    def verdict(self, success):
        """Prints how many checks failed (or `success` when none did); the process's exit code."""
        print(f"{len(self.failures)} failed" if self.failures else success)
        return 1 if self.failures else 0

"""The tour helpers (Client.tour_legs, tour_flybys, plot_tour) against a real agad, and the legs'
end states checked by an independent two-body propagation: each leg's departure state, flown for
its time of flight with the client's universal-variable propagator, reaches the arrival body's
position and the leg's arrival velocity (the daemon's Lambert solve and this check share no code)."""
import json
import math
import os
import unittest

from aga_client import Client, describe_progress, kepler_propagate

from .daemon import Daemon

EXAMPLES = os.path.join(os.environ.get("AGA_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", "..", "..")),
                        "examples")


def norm(v):
    return math.sqrt(sum(x * x for x in v))


class TourTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.daemon = Daemon("--workers", "2")
        cls.client = Client(cls.daemon.url)
        with open(os.path.join(EXAMPLES, "tour_cassini1.json")) as f:
            job = json.load(f)
        # A short search: the checks are of the result's shape and its physics, not the optimum.
        job["spec"]["search"].update({"population": 16, "generations": 20, "steps": 2, "seeds": [1]})
        cls.job_id = cls.client.submit(job)
        cls.status = cls.client.wait(cls.job_id, timeout=300, progress=False)
        cls.result = cls.client.result(cls.job_id)

    @classmethod
    def tearDownClass(cls):
        cls.daemon.stop()

    def test_legs_and_flybys_as_tables(self):
        self.assertEqual(self.status["status"], "succeeded")
        legs = self.client.tour_legs(self.job_id)
        self.assertEqual(len(legs), 5)
        self.assertEqual([(r["from"], r["to"]) for r in legs],
                         [("Earth", "Venus"), ("Venus", "Venus"), ("Venus", "Earth"), ("Earth", "Jupiter"),
                          ("Jupiter", "Saturn")])
        rows = list(legs)
        for a, b in zip(rows, rows[1:]):
            self.assertEqual(a["arrival_tdb_s"], b["departure_tdb_s"])
            self.assertEqual(a["arrival_position_m"], b["departure_position_m"])
        for r in rows:
            self.assertAlmostEqual(r["v_inf_departure_norm_mps"], norm(r["v_inf_departure_mps"]), places=9)
            self.assertAlmostEqual(r["time_of_flight_days"], (r["arrival_tdb_s"] - r["departure_tdb_s"]) / 86400.0,
                                   places=9)
        # The same table from a result document already fetched.
        self.assertEqual(self.client.tour_legs(self.result).rows, legs.rows)
        flybys = self.client.tour_flybys(self.job_id)
        self.assertEqual([f["body"] for f in flybys], ["Venus", "Venus", "Earth", "Jupiter"])
        self.assertIn("dv_mps", flybys.columns)
        with self.assertRaises(ValueError):
            self.client.tour_legs({"summary": {}})

    def test_each_leg_flies_to_its_arrival_by_two_body_propagation(self):
        for r in self.client.tour_legs(self.result):
            tof = r["arrival_tdb_s"] - r["departure_tdb_s"]
            pos, vel = kepler_propagate(r["departure_position_m"], r["departure_velocity_mps"], tof)
            miss = norm([a - b for a, b in zip(pos, r["arrival_position_m"])])
            dv = norm([a - b for a, b in zip(vel, r["arrival_velocity_mps"])])
            # 10 m on arcs of 1e11-1e12 m and 0.01 mm/s (found: at most 0.4 m and 1e-7 m/s), far below
            # what a wrong frame, body or epoch would give (the bodies move ~30 km/s).
            self.assertLess(miss, 10.0, f"{r['from']}-{r['to']}: the arc misses the arrival by {miss:.3g} m")
            self.assertLess(dv, 1e-5, f"{r['from']}-{r['to']}: arrival velocity off by {dv:.3g} m/s")

    def test_kepler_propagate_closes_an_orbit(self):
        # An ellipse returns to its start after one period (a = 1 AU, e = 0.5), both directions.
        mu, a, e = 1.3271244004193938e20, 1.495978707e11, 0.5
        rp = a * (1 - e)
        vp = math.sqrt(mu * (1 + e) / rp)
        period = 2 * math.pi * math.sqrt(a ** 3 / mu)
        for dt in (period, -period):
            r, v = kepler_propagate([rp, 0, 0], [0, vp, 0], dt, mu)
            self.assertLess(norm([r[0] - rp, r[1], r[2]]), 1e-3 * rp * 1e-6)
            self.assertLess(abs(v[1] - vp), 1e-6 * vp)
        # Half a period: apoapsis, on the far side.
        r, _ = kepler_propagate([rp, 0, 0], [0, vp, 0], period / 2, mu)
        self.assertAlmostEqual(r[0] / (-a * (1 + e)), 1.0, places=9)

    def test_progress_words_and_plot(self):
        self.assertEqual(describe_progress({"step": 2, "steps": 10, "evaluations": 400}), "evals 400  step 2/10")
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            self.skipTest("matplotlib is not installed")
        from aga_client import plot_tour

        fig = plot_tour(self.client, self.result)
        ax = fig.axes[0]
        self.assertEqual(ax.get_xlabel(), "x, ecliptic J2000 [AU]")
        self.assertGreaterEqual(len(ax.lines), 5 + 4)  # legs, orbits, markers


if __name__ == "__main__":
    unittest.main()

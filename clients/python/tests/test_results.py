"""GET /v1/results: name_prefix, cursor pagination, inputs, and unknown parameters (docs/api.md,
"Routes"; docs/service.md, "Result rows")."""
import json
import unittest
import urllib.error
import urllib.request

from aga_client import AgaError, Client

from .daemon import Daemon


class ResultsQueryTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.daemon = Daemon("--workers", "2")
        cls.client = Client(cls.daemon.url)
        c = cls.client
        # Names with LIKE's wildcards, so that a prefix match done with LIKE would show.
        cls.names = ["pipe_%d" % i for i in range(7)] + ["pipeX1", "pi%e", "other"]
        cls.ids = []
        for k, name in enumerate(cls.names):
            cls.ids.append(c.submit("sleep", {"seconds": 0.01 * (k % 3)}, name=name))
        for i in cls.ids:
            c.wait(i, timeout=60, progress=False)

    @classmethod
    def tearDownClass(cls):
        cls.daemon.stop()

    def get(self, query):
        return self.client._json("GET", "/v1/results", query=query)

    def test_name_prefix_is_a_plain_prefix(self):
        names = sorted(r["name"] for r in self.get({"name_prefix": "pipe_"})["results"])
        self.assertEqual(names, sorted("pipe_%d" % i for i in range(7)))
        self.assertEqual([r["name"] for r in self.get({"name_prefix": "pi%"})["results"]], ["pi%e"])
        self.assertEqual(len(self.get({"name_prefix": "pipe"})["results"]), 8)
        self.assertEqual(self.get({"name_prefix": "nothing"})["results"], [])

    def test_cursor_pages_through_every_row_once_in_order(self):
        pages, cursor = [], None
        while True:
            doc = self.get({"name_prefix": "pipe", "limit": 3, "cursor": cursor})
            pages.append([r["id"] for r in doc["results"]])
            cursor = doc["next_cursor"]
            if cursor is None:
                break
            self.assertIsInstance(cursor, str)
        self.assertEqual([len(p) for p in pages], [3, 3, 2])
        flat = [i for p in pages for i in p]
        # Newest first, as without a cursor, and the same rows as one big page.
        self.assertEqual(flat, [r["id"] for r in self.get({"name_prefix": "pipe", "limit": 100})["results"]])
        self.assertEqual(sorted(flat), sorted(self.ids[:8]))

    def test_inputs_carry_the_selected_spec_values(self):
        rows = self.get({"name_prefix": "pipe_", "inputs": "seconds,fail,no.such.key"})["results"]
        by_name = {r["name"]: r["inputs"] for r in rows}
        for k in range(7):
            self.assertEqual(by_name["pipe_%d" % k], {"seconds": 0.01 * (k % 3), "fail": False, "no.such.key": None})
        self.assertNotIn("inputs", self.get({"name_prefix": "pipe_"})["results"][0])

    def test_bad_parameters_are_400_naming_the_parameter(self):
        for query, field in (({"nmae": "x"}, "nmae"), ({"cursor": "not-a-cursor"}, "cursor"),
                             ({"inputs": "a..b"}, "inputs"), ({"inputs": "a b"}, "inputs"),
                             ({"limit": "0"}, "limit")):
            with self.assertRaises(AgaError) as ctx:
                self.get(query)
            self.assertEqual((ctx.exception.status, ctx.exception.field), (400, field), query)
        with self.assertRaises(AgaError) as ctx:
            self.get({"nmae": "x"})
        self.assertIn("unknown query parameter 'nmae'", ctx.exception.message)

    def test_client_iterates_over_every_page(self):
        rows = list(self.client.iter_results(name_prefix="pipe", page_size=2, inputs=["seconds"]))
        self.assertEqual([r["id"] for r in rows], [r["id"] for r in self.get({"name_prefix": "pipe"})["results"]])
        self.assertTrue(all("seconds" in r["inputs"] for r in rows))


if __name__ == "__main__":
    unittest.main()

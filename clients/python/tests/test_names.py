"""Prefix and domain rules as on the Rust side; service names under the prefix."""

import unittest

from bilbo_client.names import ServiceNames, check_domain


class Names(unittest.TestCase):
    def test_default_names(self):
        n = ServiceNames()
        self.assertEqual(n.bag_metrics, "bilbo/v1/bag_metrics")
        self.assertEqual(n.events, "bilbo/v1/events")
        self.assertEqual(n.episode, "bilbo/v1/episode")
        self.assertEqual(n.status, "bilbo/v1/status")
        self.assertEqual(ServiceNames("lab/cell-2").events, "lab/cell-2/v1/events")

    def test_bad_prefixes(self):
        cases = [
            ("", "must not be empty"),
            ("x" * 65, "65 bytes long; at most 64"),
            ("bil bo", "contains ' '"),
            ("/bilbo", "empty segment"),
            ("bilbo//x", "empty segment"),
            ("a/../b", "empty segment"),
            ("bilbö", "contains 'ö'"),
        ]
        for prefix, text in cases:
            with self.assertRaises(ValueError) as cm:
                ServiceNames(prefix)
            self.assertIn(text, str(cm.exception), prefix)
            self.assertIn("service prefix", str(cm.exception))

    def test_domains(self):
        self.assertIsNone(check_domain(None))
        self.assertEqual(check_domain("bilbo_lab_"), "bilbo_lab_")
        with self.assertRaises(ValueError) as cm:
            check_domain("a/b")
        self.assertIn("iceoryx2 domain prefix", str(cm.exception))
        self.assertNotIn("and /", str(cm.exception))


if __name__ == "__main__":
    unittest.main()

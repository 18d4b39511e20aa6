"""Commands are built as the daemon expects them; bad arguments fail before sending."""

import unittest

from bilbo_client import codes, commands, validate


class Commands(unittest.TestCase):
    def test_start(self):
        c = commands.start(7, "A", "hard", "bilbo", "opt")
        validate.command(c)
        self.assertEqual(c.request_id, 7)
        self.assertEqual(codes.COMMAND.name(c.command), "start")
        self.assertEqual(codes.INITIAL_STATE.name(c.state), "hard")
        self.assertEqual(codes.EPISODE_MODE.name(c.mode), "bilbo")
        self.assertEqual(codes.METHOD.name(c.method), "opt")
        self.assertEqual(bytes(c.bag.bytes[: c.bag.len]), b"A")
        self.assertEqual(bytes(c.reserved), b"\0" * 4)

    def test_refine_only_uses_the_linear_method(self):
        for spelling in ("refine-only", "refinement_only"):
            c = commands.start(1, "B", "easy", spelling, "tau")
            self.assertEqual(codes.EPISODE_MODE.name(c.mode), "refinement_only")
            self.assertEqual(codes.METHOD.name(c.method), "linear")
        c = commands.start(1, "B", "easy", "dynamic-only", "tc")
        self.assertEqual(codes.EPISODE_MODE.name(c.mode), "dynamic_only")
        self.assertEqual(codes.METHOD.name(c.method), "tc")

    def test_bad_arguments_name_the_argument_and_the_choices(self):
        cases = [
            (("A", "soft", "bilbo", "opt"), "state 'soft': expected one of easy, hard"),
            (("A", "hard", "fling", "opt"), "mode 'fling'"),
            (("A", "hard", "bilbo", "linear"), "method 'linear': expected one of opt, tau, tc"),
            (("", "hard", "bilbo", "opt"), "bag: a name must not be empty"),
            (("A\n", "hard", "bilbo", "opt"), "control characters (found U+000A)"),
            (("é" * 17, "hard", "bilbo", "opt"), "34 bytes of UTF-8 do not fit a name of 32"),
            ((None, "hard", "bilbo", "opt"), "bag: expected a str"),
        ]
        for args, text in cases:
            with self.assertRaises(ValueError) as cm:
                commands.start(1, *args)
            self.assertIn(text, str(cm.exception), args)

    def test_a_name_of_exactly_32_bytes_fits(self):
        c = commands.start(1, "x" * 32, "hard", "bilbo", "opt")
        self.assertEqual(c.bag.len, 32)

    def test_simple_commands_carry_no_parameters(self):
        for name in ("abort", "status", "execute"):
            c = commands.simple(3, name)
            validate.command(c)
            self.assertEqual(codes.COMMAND.name(c.command), name)
            self.assertEqual((c.state, c.mode, c.method, c.bag.len), (0, 0, 0, 0))
        with self.assertRaises(ValueError):
            commands.simple(3, "start")


if __name__ == "__main__":
    unittest.main()

"""``--controller NAME``: one option, one parser, for every command that flies a controller
(``controller``, ``up``, ``fly``, ``reproduce``, ``analyze``, ``compare``)."""
from __future__ import annotations

from mavreact.errors import UserError

HELP = ("position controller: reactive (the paper's law, default), reactive-ff (with the reference's "
        "body rate and angular acceleration fed forward, bounded) or se3 (Lee, Leok and McClamroch's "
        "geometric controller); the vehicle parameter RCT_CTRL (0, 1, 2) switches it live")


def add_controller_argument(parser, default: str | None = None, help_text: str = HELP) -> None:
    parser.add_argument("--controller", default=default, metavar="NAME", help=help_text)


def controller_name(args):
    """The ``--controller`` asked for (a ``ControllerName``, None when not given); a UserError
    naming the choices."""
    from mavreact.control.controllers import NAMES, ControllerName
    value = getattr(args, "controller", None)
    if value is None:
        return None
    try:
        return ControllerName.parse(value)
    except ValueError:
        raise UserError(f"--controller: unknown controller {value!r}; choose one of {', '.join(NAMES)}") from None


def controller_argv(args) -> list[str]:
    """``["--controller", NAME]`` to pass on to controller processes, or nothing."""
    name = controller_name(args)
    return [] if name is None else ["--controller", name.value]

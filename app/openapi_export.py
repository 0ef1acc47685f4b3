"""Write the committed ``openapi.yaml`` from the app (``python -m app.openapi_export``).

``tests/app/test_openapi.py`` fails when the committed file differs from this output.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from app.main import create_app

OPENAPI_PATH = Path(__file__).resolve().parent.parent / "openapi.yaml"


class _Dumper(yaml.SafeDumper):
    """SafeDumper that writes multi-line strings as literal blocks, for readable diffs."""


def _represent_str(dumper: yaml.SafeDumper, value: str) -> yaml.ScalarNode:
    style = "|" if "\n" in value else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)


_Dumper.add_representer(str, _represent_str)


def render_openapi_yaml() -> str:
    """The OpenAPI document as YAML, keys in the app's order (deterministic)."""
    return yaml.dump(create_app().openapi(), Dumper=_Dumper, sort_keys=False, allow_unicode=True)


def main() -> None:
    OPENAPI_PATH.write_text(render_openapi_yaml(), encoding="utf-8")
    print(f"wrote {OPENAPI_PATH}")


if __name__ == "__main__":
    main()

"""MkDocs hook: the docstrings' doctest examples render as code, not as nested block quotes.

The package's docstrings are plain prose with doctest examples (``>>>`` lines and their output), which
Markdown would read as block quotes. This hook adds one Markdown preprocessor, for the pages and for the
API reference that mkdocstrings renders with the same extensions: each run of lines that starts with
``>>>`` outside a fenced block, up to the next blank line, becomes a fenced ``pycon`` block.
"""

from __future__ import annotations

import re

from markdown import Extension
from markdown.preprocessors import Preprocessor
from mkdocs.plugins import event_priority

_FENCE = re.compile(r"^\s*(```|~~~)")


class _DoctestBlocks(Preprocessor):
    def run(self, lines: list[str]) -> list[str]:
        out: list[str] = []
        fence = None
        block: list[str] = []
        for line in [*lines, ""]:
            if block:
                if line.strip():
                    block.append(line)
                    continue
                indent = block[0][: len(block[0]) - len(block[0].lstrip())]
                out += ["", f"{indent}```pycon", *block, f"{indent}```", ""]
                block = []
            match = _FENCE.match(line)
            if match:
                fence = None if fence == match.group(1) else (fence or match.group(1))
            elif fence is None and line.lstrip().startswith(">>>"):
                block.append(line)
                continue
            out.append(line)
        return out[:-1]


class DoctestBlocksExtension(Extension):
    def extendMarkdown(self, md):  # noqa: N802 (Markdown's name)
        md.preprocessors.register(_DoctestBlocks(md), "doctest_blocks", 40)  # before fenced_code (25)


@event_priority(100)  # before mkdocstrings reads the extensions
def on_config(config):
    config.markdown_extensions.append(DoctestBlocksExtension())
    return config

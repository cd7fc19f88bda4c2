"""The ``src`` role: a repository file (``data/...``, ``validation/...``) as a link.

``{src}`validation/dem_error_bars.py``` renders the path in code font and links a copy of the file
(Sphinx's download mechanism), so each number in the guide points at the file or script it comes
from.  A path that does not exist is a warning (an error under ``-W``), so a renamed or deleted
source cannot leave a dead citation behind; a folder is shown without a link.
"""

from __future__ import annotations

from pathlib import Path

from docutils import nodes
from sphinx import addnodes
from sphinx.util import logging

logger = logging.getLogger(__name__)


def src_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    env = inliner.document.settings.env
    root = Path(env.srcdir).parent
    title, _, target = text.partition(" <")
    if target:
        target = target.rstrip(">")
    else:
        title = target = text
    target = target.strip()
    path = root / target.split("#")[0]
    literal = nodes.literal(title, title, classes=["src-path"])
    if not path.exists():
        logger.warning("src: %s does not exist in the repository", target,
                       location=(env.docname, lineno))
        return [literal], []
    if path.is_dir():
        return [literal], []
    node = addnodes.download_reference(rawtext, "", literal, reftarget="/../" + target,
                                       refdoc=env.docname, refdomain="", reftype="download",
                                       refexplicit=True, refwarn=False)
    return [node], []


def setup(app):
    app.add_role("src", src_role)
    return {"parallel_read_safe": True, "parallel_write_safe": True}

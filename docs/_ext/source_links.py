"""The ``src`` role: a repository file (``data/...``, ``validation/...``) as a link.

``{src}`validation/dem_error_bars.py``` renders the path in code font and links a copy of the file
(Sphinx's download mechanism), so each number in the guide points at the file or script it comes
from.  A file that moved into a subfolder of its top folder is found by its name; a path that
cannot be found is a warning (an error under ``-W``), so a renamed or deleted source cannot leave
a dead citation behind.  A folder is shown without a link.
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
    if not path.exists():
        # a file moved into a subfolder of its top folder (validation/x.py ->
        # validation/studies/x.py) is found by its name
        parts = Path(target).parts
        found = sorted((root / parts[0]).glob(f"**/{parts[-1]}")) if len(parts) > 1 else []
        if len(found) == 1:
            path = found[0]
            target = path.relative_to(root).as_posix()
            if title == text:
                title = target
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

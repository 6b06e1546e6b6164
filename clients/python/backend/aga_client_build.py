"""The PEP 517 build backend of aga_client, in the source tree (pyproject.toml: backend-path).

Why not setuptools: setuptools before 70.1 builds wheels only with the separate `wheel` package,
which neither Debian's venv nor pyenv's Python 3.11 has, and pip's build isolation would have to
download both from an index this project cannot assume. A pure-Python package with one console
script needs none of that: this backend writes the wheel with the standard library alone, so
`python3 -m pip install ./clients/python` works in any fresh venv of Python 3.11+ with no network
and no extra package.

Formats: the wheel is the binary distribution format (PEP 427, "Binary distribution format" of
the Python Packaging User Guide's specifications); its METADATA is core metadata 2.1 (PEP 566) from
the [project] table (PEP 621); the sdist is the source distribution format (PEP 517, "sdist").
"""

import base64
import hashlib
import io
import os
import tarfile
import zipfile

try:
    import tomllib
except ImportError:  # Python < 3.11: pyproject.toml asks pip for tomli there
    import tomli as tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "aga_client"
# Files of the source tree an sdist carries (besides the package), so that it builds again.
SDIST_FILES = ["pyproject.toml", "README.md", "backend/aga_client_build.py"]
# A fixed time stamp (1980-01-01, the earliest a zip can hold) so that a build is reproducible.
ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def _project():
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        project = tomllib.load(f)["project"]
    for key in ("name", "version"):
        if key not in project:
            raise ValueError(f"pyproject.toml: [project] needs '{key}'")
    return project


def _dist_name(project):
    # Names in file names are normalised with '-' and '.' as '_' (binary distribution format).
    return project["name"].replace("-", "_").replace(".", "_")


def _metadata(project):
    lines = ["Metadata-Version: 2.1", f"Name: {project['name']}", f"Version: {project['version']}"]
    if "description" in project:
        lines.append(f"Summary: {project['description']}")
    if "requires-python" in project:
        lines.append(f"Requires-Python: {project['requires-python']}")
    for requirement in project.get("dependencies", []):
        lines.append(f"Requires-Dist: {requirement}")
    for extra, requirements in project.get("optional-dependencies", {}).items():
        lines.append(f"Provides-Extra: {extra}")
        for requirement in requirements:
            lines.append(f'Requires-Dist: {requirement}; extra == "{extra}"')
    return "\n".join(lines) + "\n"


def _entry_points(project):
    scripts = project.get("scripts", {})
    if not scripts:
        return None
    return "[console_scripts]\n" + "".join(f"{name} = {target}\n" for name, target in scripts.items())


def _package_files():
    """(path in the archive, path on disk) of every file of the package, sorted."""
    out = []
    for folder, dirs, files in os.walk(os.path.join(ROOT, PACKAGE)):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            if name.endswith((".pyc", ".pyo")):
                continue
            disk = os.path.join(folder, name)
            out.append((os.path.relpath(disk, ROOT).replace(os.sep, "/"), disk))
    return out


def _record_hash(data):
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode("ascii")
    return f"sha256={digest}"


def _dist_info_files(project):
    files = {"METADATA": _metadata(project),
             "WHEEL": "Wheel-Version: 1.0\nGenerator: aga_client_build\nRoot-Is-Purelib: true\nTag: py3-none-any\n"}
    entry_points = _entry_points(project)
    if entry_points:
        files["entry_points.txt"] = entry_points
    return files


def _write_dist_info(directory, project):
    name = f"{_dist_name(project)}-{project['version']}.dist-info"
    os.makedirs(os.path.join(directory, name), exist_ok=True)
    for file, text in _dist_info_files(project).items():
        with open(os.path.join(directory, name, file), "w", encoding="utf-8") as f:
            f.write(text)
    return name


# PEP 517 hooks. Nothing is needed to build on Python 3.11+ (tomllib is in the standard library).
def get_requires_for_build_wheel(config_settings=None):
    return []


def get_requires_for_build_sdist(config_settings=None):
    return []


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    return _write_dist_info(metadata_directory, _project())


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    project = _project()
    dist = _dist_name(project)
    dist_info = f"{dist}-{project['version']}.dist-info"
    wheel_name = f"{dist}-{project['version']}-py3-none-any.whl"
    record = []

    def add(archive, path, data):
        info = zipfile.ZipInfo(path, ZIP_TIME)
        info.external_attr = 0o644 << 16
        info.compress_type = zipfile.ZIP_DEFLATED
        archive.writestr(info, data)
        record.append(f"{path},{_record_hash(data)},{len(data)}")

    with zipfile.ZipFile(os.path.join(wheel_directory, wheel_name), "w") as archive:
        for path, disk in _package_files():
            with open(disk, "rb") as f:
                add(archive, path, f.read())
        for file, text in _dist_info_files(project).items():
            add(archive, f"{dist_info}/{file}", text.encode("utf-8"))
        record.append(f"{dist_info}/RECORD,,")  # RECORD cannot hold its own hash
        info = zipfile.ZipInfo(f"{dist_info}/RECORD", ZIP_TIME)
        info.external_attr = 0o644 << 16
        archive.writestr(info, "\n".join(record) + "\n")
    return wheel_name


def build_sdist(sdist_directory, config_settings=None):
    project = _project()
    base = f"{_dist_name(project)}-{project['version']}"
    sdist_name = f"{base}.tar.gz"

    def add(archive, path, data):
        info = tarfile.TarInfo(f"{base}/{path}")
        info.size = len(data)
        info.mode = 0o644
        archive.addfile(info, io.BytesIO(data))

    with tarfile.open(os.path.join(sdist_directory, sdist_name), "w:gz", format=tarfile.PAX_FORMAT) as archive:
        add(archive, "PKG-INFO", _metadata(project).encode("utf-8"))
        for path in SDIST_FILES:
            with open(os.path.join(ROOT, path), "rb") as f:
                add(archive, path, f.read())
        for path, disk in _package_files():
            with open(disk, "rb") as f:
                add(archive, path, f.read())
    return sdist_name

"""``ros2 bag reindex``: make a bag whose recorder was killed (or whose file was cut short) complete again.

For every MCAP file without its footer (or with a torn last chunk) the readable part is copied into a
new, finished MCAP file (summary, indexes, statistics, the custom data record); the original is kept next
to it as ``<file>.mcap.unfinished``. ``metadata.yaml`` is then rebuilt from what the files really contain
(also when it is missing; ``custom_data`` from the old metadata.yaml, else from the files). Complete files
are left untouched.

``BAG`` is a bag directory or one ``.mcap`` file (what ``ros2 bag info`` accepts and names): a file of a bag
directory (a ``metadata.yaml`` next to it lists it) reindexes that directory; any other ``.mcap`` file is
finished in place as a single-file bag (no metadata.yaml is written next to it). The first line returned
says which.
"""

from __future__ import annotations

import os
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

from fly_g1_sim.bag import (
    CUSTOM_DATA_RECORD,
    MCAP_PROFILE,
    METADATA_FILE,
    SCHEMA_ENCODING,
    SERIALIZATION,
    BagError,
    metadata,
)
from fly_g1_sim.bag.metadata import FileInfo, TopicInfo
from fly_g1_sim.bag.reader import FileScan, iter_file, scan_file


def _rewrite(path: Path, scan: FileScan) -> FileScan:
    """Copy the readable messages of ``path`` into a finished MCAP file at the same path. A write that
    fails (a full disk: ENOSPC) is a BagError naming the file and the reason; the temporary file is removed
    and the original left as it was."""
    tmp = path.with_name(path.name + ".reindex.tmp")
    try:
        _copy_readable(path, tmp, scan)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise BagError(
            f"bag '{path.parent}': cannot reindex {path.name}: {exc.strerror or exc}; "
            f"{path.name} is unchanged (free space and run reindex again)"
        ) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    keep = path.with_name(path.name + ".unfinished")
    os.replace(path, keep)
    os.replace(tmp, path)
    return scan_file(path)


def _copy_readable(path: Path, tmp: Path, scan: FileScan) -> None:
    """Write the readable messages of ``path`` (its ``scan``) as a finished MCAP file ``tmp``, fsynced."""
    with open(tmp, "wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile=MCAP_PROFILE, library="fly_g1 reindex")
        writer.add_metadata(CUSTOM_DATA_RECORD, scan.custom_data)
        schema_ids: dict[str, int] = {}
        channel_ids: dict[str, int] = {}
        for msg in iter_file(path):
            if msg.topic not in channel_ids:
                if msg.type not in schema_ids:
                    schema_ids[msg.type] = writer.register_schema(
                        msg.type, SCHEMA_ENCODING, scan.schemas[msg.type].encode("utf-8")
                    )
                channel_ids[msg.topic] = writer.register_channel(
                    msg.topic,
                    SERIALIZATION,
                    schema_ids[msg.type],
                    {"offered_qos_profiles": scan.qos.get(msg.topic, ""), "topic_type_hash": ""},
                )
            writer.add_message(channel_ids[msg.topic], msg.log_time_ns, msg.data, msg.log_time_ns)
        writer.finish()
        out.flush()
        os.fsync(out.fileno())


def _listed_in(bag_dir: Path, name: str) -> bool:
    """Whether ``bag_dir``'s metadata.yaml lists the storage file ``name``."""
    try:
        info = metadata.load(bag_dir)
    except BagError:
        return False
    return any(Path(str(rel)).name == name for rel in info.get("relative_file_paths") or [])


def reindex_file(path: Path) -> list[str]:
    """Finish the lone MCAP file ``path`` in place (original kept as ``<file>.unfinished``)."""
    scan = scan_file(path)
    if scan.complete:
        return [f"{path}: a single-file bag, complete: nothing to do"]
    done = [f"{path}: a single-file bag (no {METADATA_FILE} lists it): reindexed in place"]
    done.append(f"{path.name}: {scan.problem}; kept {scan.count} messages in {scan.chunks} chunks")
    _rewrite(path, scan)
    done.append(f"{path.name}: finished; the original is kept as {path.name}.unfinished")
    return done


def reindex(bag: str | Path) -> list[str]:
    """Finish the bag at ``bag`` (a directory, or one .mcap file: see the module docstring); returns
    what was done, first which bag was reindexed."""
    bag = Path(bag)
    if bag.is_file():
        if (bag.parent / METADATA_FILE).is_file() and _listed_in(bag.parent, bag.name):
            lines = reindex_dir(bag.parent)
            return [
                f"{bag}: a storage file of bag directory '{bag.parent}': reindexed that directory",
                *lines,
            ]
        return reindex_file(bag)
    if not bag.is_dir():
        raise BagError(f"bag '{bag}' does not exist (give a bag directory or an .mcap file)")
    return [f"{bag}: bag directory", *reindex_dir(bag)]


def reindex_dir(bag_dir: Path) -> list[str]:
    """Finish every unfinished file of ``bag_dir`` and rewrite its metadata.yaml; returns what was done."""
    old: dict = {}
    if (bag_dir / METADATA_FILE).is_file():
        try:
            old = metadata.load(bag_dir)
        except BagError:
            old = {}
    files = sorted(bag_dir.glob("*.mcap"), key=lambda p: (len(p.name), p.name))
    if not files:
        raise BagError(f"bag '{bag_dir}': no .mcap files to reindex")
    done: list[str] = []
    topics: dict[str, TopicInfo] = {}
    infos: list[FileInfo] = []
    custom: dict[str, str] = {}
    for path in files:
        scan = scan_file(path)
        custom = custom or scan.custom_data
        if not scan.complete:
            done.append(f"{path.name}: {scan.problem}; kept {scan.count} messages in {scan.chunks} chunks")
            scan = _rewrite(path, scan)
        for topic, count in scan.counts.items():
            if topic not in topics:
                qos = yaml.safe_load(scan.qos.get(topic) or "[]") or []
                topics[topic] = TopicInfo(topic, scan.types[topic], qos if isinstance(qos, list) else [])
            topics[topic].count += count
        infos.append(FileInfo(path.name, scan.start_ns, scan.end_ns, scan.count))
    metadata.write(bag_dir, metadata.build(topics, infos, old.get("custom_data") or custom or None))
    done.append(f"{METADATA_FILE}: {sum(f.count for f in infos)} messages in {len(infos)} file(s)")
    return done

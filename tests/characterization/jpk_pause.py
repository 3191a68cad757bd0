"""A real JPK force curve with a dwell put into it, written as a JPK file.

The recorded extend and retract of tests/data/afm/fmt-jpk-fd_spot3-0192
are kept sample for sample; between them go pause segments of the protocol
of issue 22.2b: a constant-force hold while the stage creeps toward the
sample, with sine modulations of the height that the force follows through
the contact stiffness the extend ends with. The pause is encoded as the
instrument encodes its channels (big-endian 16-bit integers under each
channel's linear recipe, read back from the recorded segment), and its
header is the extend's with the style, name, point count and duration of a
pause, so that any JPK reader sees a three-segment (or longer) record.
"""

from __future__ import annotations

import io
import re
import zipfile
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).parents[1] / "data" / "afm" / "fmt-jpk-fd_spot3-0192.jpk-force"
CHANNELS = ("height", "vDeflection", "strainGaugeHeight")


def _recipe(raw: np.ndarray, si: np.ndarray) -> tuple[float, float]:
    """(slope, offset) of the channel's integer -> SI map (exactly linear)."""
    slope, offset = np.polyfit(raw.astype(float), si, 1)
    return float(slope), float(offset)


def _encode(si: np.ndarray, recipe) -> bytes:
    slope, offset = recipe
    return np.clip(np.round((si - offset) / slope), -32768, 32767).astype(">i2").tobytes()


def _header(text: str, *, kind: str, n: int, duration: float) -> str:
    """The extend's header made a pause's: ``kind`` is ``force`` or ``height``
    (what the feedback holds)."""
    subs = {r"(settings(?:\.segment-settings)?\.style)=\w+": r"\1=pause",
            r"(name\.name|identifier\.name)=[\w-]+": r"\1=pause-spm",
            r"(segment-settings\.type)=[\w-]+": rf"\1=constant-{kind}-pause",
            r"(num-points|expected-num-points)=\d+": rf"\1={n}",
            r"((?:segment-header|segment-settings)\.duration|expected-duration)=[\d.Ee+-]+":
                rf"\g<1>={duration!r}"}
    for pat, rep in subs.items():
        text = re.sub(pat, rep, text)
    return text


def _source():
    """The recorded segments of SOURCE in SI, each channel's integer -> SI
    recipe, and the zip's members."""
    import afmformats
    rec = afmformats.load_data(SOURCE)[0]
    with zipfile.ZipFile(SOURCE) as z:
        blobs = {n: z.read(n) for n in z.namelist() if not n.endswith("/")}
    seg0 = rec["segment"] == 0
    raw = {c: np.frombuffer(blobs[f"segments/0/channels/{c}.dat"], ">i2") for c in CHANNELS}
    si = {"height": rec["height (piezo)"][seg0], "vDeflection": rec["force"][seg0],
          "strainGaugeHeight": rec["height (measured)"][seg0]}
    recipe = {c: _recipe(raw[c], si[c]) for c in CHANNELS}
    return rec, si, recipe, blobs


def write_with_pause(dst: Path, *, hold="force", duration=0.5, creep=200e-9,
                     modulation=15e-9, cycles=6, relax=0.4, pre_pause=0.0,
                     retract=True, seed=0) -> dict:
    """Write SOURCE with a pause between extend and retract, and optionally
    one of ``pre_pause`` seconds before the extend (JPK's pause before the
    first segment, at the start height).

    ``hold="force"``: the feedback holds the force while the stage creeps
    ``creep`` [m] toward the sample and ``cycles`` sine modulations of
    amplitude ``modulation`` [m] run (afmformats calls a three-segment record
    of this kind creep-compliance). ``hold="height"``: the stage holds its
    height and the force relaxes by the fraction ``relax`` (stress
    relaxation; with a pre-pause, four segments). Returns the point count of
    each segment and the extend's last force [N]."""
    rec, si, recipe, blobs = _source()
    h_end, f_end = si["strainGaugeHeight"][-1], si["vDeflection"][-1]
    tail = slice(-100, None)
    k_contact = -np.polyfit(si["strainGaugeHeight"][tail], si["vDeflection"][tail], 1)[0]
    noise = float(np.std(np.diff(si["vDeflection"][:200])) / np.sqrt(2))
    n_ext = si["vDeflection"].size
    rate = n_ext / float(rec.metadata["duration approach"])
    rng = np.random.default_rng(seed)
    head0 = blobs["segments/0/segment-header.properties"].decode("latin-1")
    segments = []  # (header bytes, {channel: SI or raw bytes})
    if pre_pause:
        n = int(round(pre_pause * rate))
        start = {c: np.full(n, si[c][0]) for c in CHANNELS}
        start["vDeflection"] = si["vDeflection"][0] + rng.normal(0, noise, n)
        segments.append((_header(head0, kind="height", n=n, duration=pre_pause), start))
    segments.append((head0, "segments/0"))
    n = int(round(duration * rate))
    t = np.arange(n) / rate
    if hold == "force":
        sink = creep * (1 - np.exp(-3 * t / duration)) / (1 - np.exp(-3))
        swing = modulation * np.sin(2 * np.pi * cycles * t / duration)
        dh, force = -sink - swing, f_end + k_contact * swing
    else:
        dh, force = 0 * t, f_end * (1 - relax * (1 - np.exp(-5 * t / duration)))
    chans = {"height": si["height"][-1] + dh, "vDeflection": force + rng.normal(0, noise, n),
             "strainGaugeHeight": h_end + dh}
    segments.append((_header(head0, kind=hold, n=n, duration=duration), chans))
    if retract:
        segments.append((blobs["segments/1/segment-header.properties"].decode("latin-1"),
                         "segments/1"))
    shift = {c: (0.0 if c == "vDeflection" or hold != "force" else -creep / recipe[c][0])
             for c in CHANNELS}
    out, counts = {}, []
    for j, (head, data) in enumerate(segments):
        out[f"segments/{j}/segment-header.properties"] = head.encode("latin-1")
        for c in CHANNELS:
            if isinstance(data, str):  # a recorded segment (the retract after the creep)
                ints = np.frombuffer(blobs[f"{data}/channels/{c}.dat"], ">i2").astype(float)
                if data.endswith("1"):
                    ints = ints + shift[c]
                blob = np.clip(np.round(ints), -32768, 32767).astype(">i2").tobytes()
            else:
                blob = _encode(data[c], recipe[c])
            out[f"segments/{j}/channels/{c}.dat"] = blob
        counts.append(len(out[f"segments/{j}/channels/height.dat"]) // 2)
    head = blobs["header.properties"].decode("latin-1")
    head = re.sub(r"force-segments\.count=\d+", f"force-segments.count={len(counts)}", head)
    head = re.sub(r"extended-pause-time=[\d.Ee+-]+", f"extended-pause-time={duration!r}", head)
    out["header.properties"] = head.encode("latin-1")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        parts = [n.split("/")[:-1] for n in out]
        for folder in sorted({"/".join(p[:i]) + "/" for p in parts for i in range(1, len(p) + 1)}):
            z.writestr(folder, b"")
        for name in sorted(out):
            z.writestr(name, out[name])
    dst.write_bytes(buf.getvalue())
    return {"counts": counts, "hold_force": float(f_end), "k_contact": float(k_contact)}

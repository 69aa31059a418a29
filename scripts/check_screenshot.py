"""Checks a Rerun viewer screenshot: the file exists, is 1280x800-ish, and both the left part
(the 3-D view) and the right part (the plots) hold real content, not a blank or error screen.

Content measures per region: the spread of grey levels and the number of distinct colours.
A blank or single-colour error screen has almost none of either. Exit 0 when it passes."""
import sys

from PIL import Image, ImageStat


def region_ok(img, box, name):
    part = img.crop(box).convert("RGB")
    stat = ImageStat.Stat(part.convert("L"))
    colours = len(part.getcolors(maxcolors=1 << 20) or [])
    ok = stat.stddev[0] > 8.0 and colours > 200
    print(f"  {name}: grey stddev {stat.stddev[0]:.1f}, {colours} colours -> {'ok' if ok else 'BLANK'}")
    return ok


def main(path):
    try:
        img = Image.open(path)
    except OSError as e:
        print(f"  no screenshot: {e}")
        return 1
    w, h = img.size
    print(f"  {path}: {w}x{h}")
    if w < 600 or h < 400:
        return 1
    # The blueprint puts the 3-D view on the left half and the plots on the right half; leave out
    # the top bar and the time panel at the bottom.
    top, bottom = int(0.08 * h), int(0.75 * h)
    left = region_ok(img, (int(0.02 * w), top, int(0.45 * w), bottom), "3-D view")
    right = region_ok(img, (int(0.55 * w), top, int(0.98 * w), bottom), "plots")
    return 0 if left and right else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))

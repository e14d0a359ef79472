"""Independent check of a BVH file written by reseq: read it with bvhio, print what it saw.

Usage: python read_bvh.py FILE.bvh  ->  prints "frames=<n> joints=<m> frame_time=<t>"
"""
import sys

import bvhio


def count(joint):
    return 1 + sum(count(c) for c in joint.Children)


container = bvhio.readAsBvh(sys.argv[1])
print(f"frames={container.FrameCount} joints={count(container.Root)} frame_time={container.FrameTime}")

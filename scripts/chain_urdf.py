#!/usr/bin/env python3
"""Writes a URDF chain of N revolute links (mass M kg, length L m) to stdout.

Usage: scripts/chain_urdf.py N [M] [L]

Each link is a uniform rod along z with its joint axis along -y (the x-z plane): a
development aid for timing the loader and the model builder on long chains.
"""
import sys


def main():
    n = int(sys.argv[1])
    m = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    length = float(sys.argv[3]) if len(sys.argv) > 3 else 1.0
    i = m * length * length / 12.0
    out = [f'<robot name="chain{n}">', '<link name="world"/>']
    for k in range(n):
        parent = "world" if k == 0 else f"l{k - 1}"
        z = 0.0 if k == 0 else length
        out.append(
            f'<link name="l{k}"><inertial><origin xyz="0 0 {length / 2}"/><mass value="{m}"/>'
            f'<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="0"/></inertial></link>'
        )
        out.append(
            f'<joint name="j{k}" type="continuous"><parent link="{parent}"/><child link="l{k}"/>'
            f'<origin xyz="0 0 {z}"/><axis xyz="0 -1 0"/></joint>'
        )
    out.append("</robot>")
    print("\n".join(out))


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Writes a tiny TorchScript controller for the pendulum (2 obs -> 1 action).

usage: make_torchscript_fixture.py OUT.pt

The module computes u = -(a * theta + b * theta_dot) through a 2-4-1 tanh network whose
weights are fixed below, so the test can check its actions against the same formula in C++.
Needs Debian's python3-torch.
"""
import sys

import torch


class Fixture(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.hidden = torch.nn.Linear(2, 4)
        self.out = torch.nn.Linear(4, 1)
        with torch.no_grad():
            self.hidden.weight.copy_(torch.tensor([[1.0, 0.5], [-0.5, 1.0], [0.25, -0.25], [2.0, 0.0]]))
            self.hidden.bias.copy_(torch.tensor([0.1, -0.1, 0.0, 0.2]))
            self.out.weight.copy_(torch.tensor([[-3.0, 1.0, 2.0, -0.5]]))
            self.out.bias.copy_(torch.tensor([0.3]))

    def forward(self, x):
        return self.out(torch.tanh(self.hidden(x)))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    torch.jit.script(Fixture()).save(sys.argv[1])

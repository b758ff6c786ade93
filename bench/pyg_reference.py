"""The PyTorch Geometric peer of `cargo run --release --bin bench`: the same MPNN cases at the same shapes.

mpnn_train: one optimiser step (forward, backward, Adam at 1e-3) on 32 complete graphs of 4 parts, psi 768,
hidden 256, language 384, for T = 1, 3 and 5. mpnn_infer: one object of 4 parts, T = 3, eval mode, no grad.
--parts N adds mpnn_train T = 3 on complete graphs of N parts, as many graphs as keep about 4,000 ordered pairs
per step (16 of 16 parts, 1 of 64), as the Rust bench's scaling rows do.
The network is the paper's, as `artigraph::bench::paper_mpnn` builds it: per round GINEConv (h = Linear-BN-ReLU-
Linear, learned eps, edge features projected to the node width) then the edge update network (three Linear +
BatchNorm layers, ReLU, ReLU, then a sigmoid on the two states) over [x_i, x_j, e_ij]; edge features start as
zeros; a language head on the last nodes. The loss is the Rust case's stand-in, mean(X^2) + mean(chi^2), so that
both sides time the same work. Timing: 5 warm-up repetitions, then the mean of 30 (1 and 1 with --quick).

    python bench/pyg_reference.py --threads 2 --json peer.json
    python bench/pyg_reference.py --threads 2 --parts 16 --parts 64
"""

import torch
from torch import nn
from torch_geometric.nn import GINEConv

from peer import parser, report, start, timed

JOINT = 5


class EdgeUpdate(nn.Module):
    def __init__(self, node_dim, hidden=128):
        super().__init__()
        self.layers = nn.ModuleList(
            [nn.Linear(2 * node_dim + JOINT, hidden), nn.Linear(hidden, hidden), nn.Linear(hidden, JOINT)]
        )
        self.norms = nn.ModuleList([nn.BatchNorm1d(hidden), nn.BatchNorm1d(hidden), nn.BatchNorm1d(JOINT)])

    def forward(self, x, edge_index, edge_attr):
        i, j = edge_index
        h = torch.cat([x[i], x[j], edge_attr], dim=1)
        for k, (layer, norm) in enumerate(zip(self.layers, self.norms)):
            h = norm(layer(h))
            if k < 2:
                h = torch.relu(h)
        return torch.cat([h[:, :3], torch.sigmoid(h[:, 3:])], dim=1)


class Mpnn(nn.Module):
    def __init__(self, iterations, input_dim=768, hidden=256, lang_dim=384, edge_hidden=128):
        super().__init__()
        self.convs = nn.ModuleList()
        self.edges = nn.ModuleList()
        for t in range(iterations):
            width = input_dim if t == 0 else hidden
            h = nn.Sequential(nn.Linear(width, hidden), nn.BatchNorm1d(hidden), nn.ReLU(), nn.Linear(hidden, hidden))
            self.convs.append(GINEConv(h, train_eps=True, edge_dim=JOINT))
            self.edges.append(EdgeUpdate(hidden, edge_hidden))
        self.lang_head = nn.Linear(hidden, lang_dim)

    def forward(self, x, edge_index):
        e = x.new_zeros(edge_index.shape[1], JOINT)
        for conv, edge in zip(self.convs, self.edges):
            x = conv(x, edge_index, e)
            e = edge(x, edge_index, e)
        return self.lang_head(x), e


def complete_graphs(graphs, parts):
    src, dst = [], []
    for g in range(graphs):
        for i in range(parts):
            for j in range(parts):
                if i != j:
                    src.append(g * parts + i)
                    dst.append(g * parts + j)
    return torch.tensor([src, dst], dtype=torch.long)


def scaling_graphs(parts):
    """Graphs per step for the scaling rows: about 4,000 ordered pairs (artigraph::bench::scaling_graphs)."""
    return max(1, 4000 // (parts * (parts - 1)))


def mpnn_train(iterations, repeats, graphs=32, parts=4):
    edges = complete_graphs(graphs, parts)
    psi = torch.randn(graphs * parts, 768)
    model = Mpnn(iterations)
    model.train()
    optim = torch.optim.Adam(model.parameters(), lr=1e-3, eps=1e-5)

    def step():
        optim.zero_grad(set_to_none=True)
        lang, chi = model(psi, edges)
        loss = lang.pow(2).mean() + chi.pow(2).mean()
        loss.backward()
        optim.step()

    seconds = timed(repeats, step)
    pairs = graphs * parts * (parts - 1)
    scaling = (graphs, parts) != (32, 4)
    shape = "32 graphs x 4 parts, psi 768, hidden 256, lang 384"
    if scaling:
        shape = f"{graphs} graphs x {parts} parts, {pairs} pairs, psi 768, hidden 256, lang 384; " \
            f"{seconds / pairs * 1e6:.2f} us/pair"
    return {
        "case": f"mpnn_train T={iterations} ({parts} parts)" if scaling else f"mpnn_train T={iterations}",
        "shape": shape,
        "seconds": seconds,
        "value": graphs / seconds,
        "unit": "graphs/s",
    }


def mpnn_infer(repeats):
    edges = complete_graphs(1, 4)
    psi = torch.randn(4, 768)
    model = Mpnn(3)
    model.eval()

    def run():
        with torch.no_grad():
            _, chi = model(psi, edges)
            chi.numpy()

    seconds = timed(repeats, run)
    return {
        "case": "mpnn_infer T=3",
        "shape": "1 object x 4 parts, psi 768",
        "seconds": seconds,
        "value": seconds * 1e3,
        "unit": "ms/object",
    }


def main():
    p = parser(__doc__)
    p.add_argument("--parts", type=int, action="append", default=[], help="add mpnn_train T=3 at N parts")
    args = p.parse_args()
    repeats = start(args, (5, 30))
    torch.manual_seed(0)
    results = [mpnn_train(t, repeats) for t in (1, 3, 5)] + [mpnn_infer(repeats)]
    # The large graphs take a good part of a second a step: a few repetitions say enough.
    few = repeats if args.quick else (1, 5)
    results += [mpnn_train(3, few, scaling_graphs(n), n) for n in args.parts]
    report(args, results)


if __name__ == "__main__":
    main()

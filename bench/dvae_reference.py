"""The plain-PyTorch peer of the Rust `dvae_train` case: Point-BERT's dVAE (`models/dvae.py`) at artigraph's shapes.

One optimiser step (forward with soft Gumbel-softmax samples at temperature 1, Chamfer-L1 of the coarse and fine
points plus 0.1 * KL, backward, Adam at 1e-3) on 32 clouds of 1024 points, grouped once beforehand by FPS and kNN
in plain torch (64 groups of 32 points, the centres' k-nearest-neighbour graph), as the Rust case groups on the
host before timing. Sizes follow `DvaeConfig`: `--config default` is configs/default.json's tokenizer (k = 16,
`fold_frame`, and the decoder's centre offsets), `--config paper` is configs/dvae_paper.json's (Point-BERT's
k = 4, widths, 8192 tokens of 768, its folding decoder). The clouds are random points on a unit sphere: the work
does not depend on the data.

    python bench/dvae_reference.py --threads 2 --json dvae_peer.json
"""

import torch
import torch.nn.functional as F
from torch import nn

from peer import parser, report, start, timed

CONFIGS = {
    "default": dict(hidden=(32, 64, 64), enc=64, tokens=256, token_dim=256, width=16, dec=64, mlp=128, fold=32,
                    scale=10.0, frame=True, k=16, offsets=True),
    "paper": dict(hidden=(128, 256, 512), enc=256, tokens=8192, token_dim=768, width=128, dec=256, mlp=1024,
                  fold=512, scale=1.0, frame=False, k=4, offsets=False),
}
GROUPS, GROUP_SIZE, GRID = 64, 32, 0.05


def fps(points, n):
    """[N, 3] -> n indices, starting from point 0."""
    picked = torch.zeros(n, dtype=torch.long)
    dist = torch.full((points.shape[0],), float("inf"))
    far = 0
    for i in range(n):
        picked[i] = far
        dist = torch.minimum(dist, ((points - points[far]) ** 2).sum(1))
        far = int(dist.argmax())
    return picked


def group(clouds, k):
    """[B, N, 3] -> neighbourhoods [B*G, M, 3] (recentred), centres [B, G, 3], centre kNN rows [B*G*k]."""
    hoods, centres, knn = [], [], []
    for b, cloud in enumerate(clouds):
        c = cloud[fps(cloud, GROUPS)]
        idx = torch.cdist(c, cloud).topk(GROUP_SIZE, largest=False).indices
        hoods.append(cloud[idx] - c[:, None])
        centres.append(c)
        knn.append(torch.cdist(c, c).topk(k, largest=False).indices + b * GROUPS)
    return torch.cat(hoods), torch.stack(centres), torch.cat(knn).reshape(-1)


class EdgeConv(nn.Module):
    def __init__(self, i, o):
        super().__init__()
        self.linear, self.norm = nn.Linear(2 * i, o, bias=False), nn.GroupNorm(4, o)

    def forward(self, x, knn, batch):
        rows, c = x.shape
        k = knn.shape[0] // rows
        xj = x[knn].reshape(rows, k, c)
        xi = x[:, None].expand(rows, k, c)
        h = self.linear(torch.cat([xj - xi, xi], 2))  # [rows, k, out]
        h = self.norm(h.reshape(batch, -1, h.shape[2]).transpose(1, 2)).transpose(1, 2)
        return F.leaky_relu(h, 0.2).reshape(rows, k, -1).amax(1)


class Dgcnn(nn.Module):
    def __init__(self, i, w, o):
        super().__init__()
        self.input = nn.Linear(i, w)
        self.layers = nn.ModuleList([EdgeConv(a, b) for a, b in [(w, 2 * w), (2 * w, 4 * w), (4 * w, 4 * w),
                                                                    (4 * w, 8 * w)]])
        self.output, self.norm = nn.Linear(18 * w, o, bias=False), nn.GroupNorm(4, o)

    def forward(self, f, knn):
        batch, g, c = f.shape
        f = self.input(f.reshape(batch * g, c))
        levels = []
        for layer in self.layers:
            f = layer(f, knn, batch)
            levels.append(f)
        f = self.output(torch.cat(levels, 1)).reshape(batch, g, -1)
        return F.leaky_relu(self.norm(f.transpose(1, 2)).transpose(1, 2), 0.2)


class Encoder(nn.Module):
    def __init__(self, hidden, enc):
        super().__init__()
        h1, h2, h3 = hidden
        self.first, self.first_bn, self.second = nn.Linear(3, h1), nn.BatchNorm1d(h1), nn.Linear(h1, h2)
        self.third, self.third_bn, self.fourth = nn.Linear(2 * h2, h3), nn.BatchNorm1d(h3), nn.Linear(h3, enc)

    def forward(self, groups):
        rows, m, _ = groups.shape
        f = self.second(F.relu(self.first_bn(self.first(groups.reshape(rows * m, 3))))).reshape(rows, m, -1)
        f = torch.cat([f.amax(1, keepdim=True).expand_as(f), f], 2).reshape(rows * m, -1)
        f = self.fourth(F.relu(self.third_bn(self.third(f))))
        return f.reshape(rows, m, -1).amax(1)


class Folding(nn.Module):
    def __init__(self, dd, mlp, fold, scale, frame):
        super().__init__()
        self.mc = GROUP_SIZE // 4
        self.mlp = nn.Sequential(nn.Linear(dd, mlp), nn.ReLU(), nn.Linear(mlp, mlp), nn.ReLU(),
                                 nn.Linear(mlp, 3 * self.mc))
        self.fold = nn.Sequential(nn.Linear(dd + 5, fold), nn.BatchNorm1d(fold), nn.ReLU(), nn.Linear(fold, fold),
                                  nn.BatchNorm1d(fold), nn.ReLU(), nn.Linear(fold, 3))
        self.frame = nn.Linear(dd, 6 * self.mc) if frame else None
        g = GRID * scale
        self.register_buffer("grid", torch.tensor([[-g, -g], [-g, g], [g, -g], [g, g]]))

    def forward(self, f):
        rows, c, mc = f.shape[0], f.shape[1], self.mc
        coarse = self.mlp(f).reshape(rows, mc, 3)
        centre = coarse[:, :, None].expand(rows, mc, 4, 3).reshape(rows, 4 * mc, 3)
        seed = self.grid[None, None].expand(rows, mc, 4, 2).reshape(rows, 4 * mc, 2)
        glob = f[:, None].expand(rows, 4 * mc, c)
        fine = self.fold(torch.cat([glob, seed, centre], 2).reshape(rows * 4 * mc, -1)).reshape(rows, 4 * mc, 3)
        fine = fine + centre
        if self.frame is not None:
            a = self.frame(f).reshape(rows, mc, 1, 6)
            s = seed.reshape(rows, mc, 4, 2)
            fine = fine + (a[..., :3] * s[..., :1] + a[..., 3:] * s[..., 1:]).reshape(rows, 4 * mc, 3)
        return coarse, fine


class Dvae(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.scale, self.offsets = c["scale"], c["offsets"]
        self.encoder = Encoder(c["hidden"], c["enc"])
        self.dgcnn_logits = Dgcnn(c["enc"], c["width"], c["tokens"])
        self.codebook = nn.Parameter(torch.randn(c["tokens"], c["token_dim"]))
        self.dgcnn_decode = Dgcnn(c["token_dim"] + 3 * c["k"] * c["offsets"], c["width"], c["dec"])
        self.decoder = Folding(c["dec"], c["mlp"], c["fold"], c["scale"], c["frame"])

    def forward(self, hoods, centres, knn, temperature):
        batch, g, _ = centres.shape
        logits = self.dgcnn_logits(self.encoder(hoods * self.scale).reshape(batch, g, -1), knn)
        sample = F.gumbel_softmax(logits, tau=temperature, hard=False, dim=2)
        tokens = sample.reshape(batch * g, -1) @ self.codebook
        if self.offsets:  # each centre's offsets to its k nearest centres, beside its token
            flat = centres.reshape(batch * g, 3)
            tokens = torch.cat([tokens, ((flat[knn].reshape(batch * g, -1, 3) - flat[:, None]) * self.scale)
                                .reshape(batch * g, -1)], 1)
        f = self.dgcnn_decode(tokens.reshape(batch, g, -1), knn)
        coarse, fine = self.decoder(f.reshape(batch * g, -1))
        return logits, coarse / self.scale, fine / self.scale


def chamfer_l1(a, b):
    d = torch.cdist(a, b)  # [rows, A, B]
    return (d.amin(2).mean(1) + d.amin(1).mean(1)).mean() / 2


def loss_of(model, hoods, centres, knn):
    logits, coarse, fine = model(hoods, centres, knn, 1.0)
    q = F.softmax(logits, 2).mean(1)
    kl = (q * (q.clamp_min(1e-20).log() + torch.log(torch.tensor(float(q.shape[1]))))).sum() / q.shape[0]
    return chamfer_l1(coarse, hoods) + chamfer_l1(fine, hoods) + 0.1 * kl


def dvae_train(name, repeats):
    torch.manual_seed(0)
    clouds = F.normalize(torch.randn(32, 1024, 3), dim=2)
    hoods, centres, knn = group(clouds, CONFIGS[name]["k"])
    model = Dvae(CONFIGS[name])
    model.train()
    optim = torch.optim.Adam(model.parameters(), lr=1e-3, eps=1e-5)

    def step():
        optim.zero_grad(set_to_none=True)
        loss_of(model, hoods, centres, knn).backward()
        optim.step()

    seconds = timed(repeats, step)
    c = CONFIGS[name]
    return {
        "case": "dvae_train" if name == "default" else f"dvae_train ({name})",
        "shape": f"32 clouds x 1024 points, {GROUPS} x {GROUP_SIZE} groups, {c['tokens']} tokens of {c['token_dim']}",
        "seconds": seconds,
        "value": 32 / seconds,
        "unit": "clouds/s",
    }


def main():
    p = parser(__doc__)
    p.add_argument("--config", choices=["default", "paper", "both"], default="both")
    args = p.parse_args()
    repeats = start(args, (2, 10))
    names = ["default", "paper"] if args.config == "both" else [args.config]
    report(args, [dvae_train(n, repeats) for n in names])


if __name__ == "__main__":
    main()

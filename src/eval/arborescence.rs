//! Decoding joints from pairwise confidences as a maximum spanning arborescence (Chu–Liu/Edmonds): the
//! best-scoring set of parent → child edges in which every part but one root has exactly one parent and there is
//! no cycle, so the answer is always a valid kinematic tree.

/// The parents decoded from the confidences of candidate pairs (`confidence[e]` for `pairs[e]`, parent first);
/// pairs not listed are impossible edges.
pub fn decode_parents(n: usize, pairs: &[[u32; 2]], confidence: &[f32]) -> Vec<Option<usize>> {
    let mut scores = vec![f32::NEG_INFINITY; n * n];
    for (&[i, j], &c) in pairs.iter().zip(confidence) {
        scores[i as usize * n + j as usize] = c;
    }
    max_spanning_arborescence(n, &scores)
}

/// The parent of every node (`None` for the root) in the maximum spanning arborescence of `scores`, where
/// `scores[i * n + j]` is the score of the edge i → j (i the parent). The root is decoded too: a virtual node
/// joins every node by an edge whose penalty outweighs any difference between two trees, so the one arborescence
/// from it that uses a single such edge is the best tree over every choice of root. That is one Edmonds run
/// instead of one per root: 300 parts decode in well under a second, not minutes. Non-finite scores are
/// impossible edges; when no single tree spans every node, no node gets a parent.
///
/// # Shapes
/// `scores`: [n, n] row-major (the diagonal is ignored); returns [n].
pub fn max_spanning_arborescence(n: usize, scores: &[f32]) -> Vec<Option<usize>> {
    assert_eq!(scores.len(), n * n, "scores must be n × n");
    if n <= 1 {
        return vec![None; n];
    }
    let mut edges: Vec<(usize, usize, f64)> = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .filter(|&(i, j)| i != j && scores[i * n + j].is_finite())
        .map(|(i, j)| (i, j, scores[i * n + j] as f64))
        .collect();
    let bound = edges.iter().map(|e| e.2.abs()).fold(0.0, f64::max);
    // Two trees differ by less than 2 · n · bound; a second root edge costs more than that.
    let penalty = 2.0 * n as f64 * (bound + 1.0) + 1.0;
    let root = n;
    edges.extend((0..n).map(|j| (root, j, -penalty)));
    let Some(chosen) = edmonds(n + 1, root, &edges) else {
        return vec![None; n];
    };
    let mut parents = vec![None; n];
    let mut roots = 0;
    for e in chosen {
        let (i, j, _) = edges[e];
        if i == root {
            roots += 1;
        } else {
            parents[j] = Some(i);
        }
    }
    if roots == 1 { parents } else { vec![None; n] }
}

/// Returns the indices into `edges` of the arborescence rooted at `root` over nodes 0..n.
fn edmonds(n: usize, root: usize, edges: &[(usize, usize, f64)]) -> Option<Vec<usize>> {
    // Best incoming edge of every non-root node.
    let mut best_in: Vec<Option<usize>> = vec![None; n];
    for (e, &(_, v, w)) in edges.iter().enumerate() {
        if v != root && best_in[v].is_none_or(|b| w > edges[b].2) {
            best_in[v] = Some(e);
        }
    }
    if (0..n).any(|v| v != root && best_in[v].is_none()) {
        return None;
    }
    // Find a cycle among the chosen edges.
    let mut cycle_id = vec![usize::MAX; n];
    let mut visited = vec![usize::MAX; n];
    let mut cycles = 0;
    for start in 0..n {
        let mut v = start;
        while v != root && visited[v] == usize::MAX && cycle_id[v] == usize::MAX {
            visited[v] = start;
            v = edges[best_in[v].unwrap_or(0)].0;
        }
        if v != root && visited[v] == start && cycle_id[v] == usize::MAX {
            // v lies on a new cycle: mark it.
            let mut u = v;
            loop {
                cycle_id[u] = cycles;
                u = edges[best_in[u].unwrap_or(0)].0;
                if u == v {
                    break;
                }
            }
            cycles += 1;
        }
    }
    if cycles == 0 {
        return Some(
            (0..n)
                .filter(|&v| v != root)
                .filter_map(|v| best_in[v])
                .collect(),
        );
    }
    // Contract every cycle into one node; other nodes keep their own.
    let mut component = vec![usize::MAX; n];
    let mut next = cycles;
    for v in 0..n {
        component[v] = if cycle_id[v] != usize::MAX {
            cycle_id[v]
        } else {
            next += 1;
            next - 1
        };
    }
    // Of the edges between two components only the best can be chosen, so only it is kept: after the first
    // contraction the graph is far smaller than the candidate pairs, and each further level is cheap.
    let mut slot = vec![usize::MAX; next * next];
    let mut contracted: Vec<(usize, usize, f64)> = Vec::new();
    let mut origin = Vec::new();
    for (e, &(u, v, w)) in edges.iter().enumerate() {
        let (cu, cv) = (component[u], component[v]);
        if cu == cv {
            continue;
        }
        // An edge into a cycle trades the cycle edge it replaces.
        let w = if cycle_id[v] != usize::MAX {
            w - edges[best_in[v].unwrap_or(0)].2
        } else {
            w
        };
        let k = &mut slot[cu * next + cv];
        if *k == usize::MAX {
            *k = contracted.len();
            contracted.push((cu, cv, w));
            origin.push(e);
        } else if w > contracted[*k].2 {
            contracted[*k].2 = w;
            origin[*k] = e;
        }
    }
    let chosen = edmonds(next, component[root], &contracted)?;
    // Expand: the chosen edges, plus every cycle edge except the one into the node where the cycle was entered.
    let mut result: Vec<usize> = chosen.iter().map(|&c| origin[c]).collect();
    let entered: Vec<usize> = result.iter().map(|&e| edges[e].1).collect();
    for v in 0..n {
        if cycle_id[v] != usize::MAX && !entered.contains(&v) {
            result.push(best_in[v].unwrap_or(0));
        }
    }
    Some(result)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_force(n: usize, scores: &[f32]) -> f64 {
        // Every assignment of a parent (or none) to every node; keep the valid single-root trees.
        let mut best = f64::NEG_INFINITY;
        let total = (n + 1).pow(n as u32);
        for code in 0..total {
            let mut c = code;
            let parents: Vec<Option<usize>> = (0..n)
                .map(|_| {
                    let p = c % (n + 1);
                    c /= n + 1;
                    (p < n).then_some(p)
                })
                .collect();
            if parents.iter().filter(|p| p.is_none()).count() != 1 {
                continue;
            }
            if parents.iter().enumerate().any(|(j, p)| *p == Some(j)) {
                continue;
            }
            let acyclic = (0..n).all(|start| {
                let mut v = start;
                for _ in 0..=n {
                    match parents[v] {
                        None => return true,
                        Some(p) => v = p,
                    }
                }
                false
            });
            if acyclic {
                let s: f64 = parents
                    .iter()
                    .enumerate()
                    .filter_map(|(j, p)| p.map(|i| scores[i * n + j] as f64))
                    .sum();
                best = best.max(s);
            }
        }
        best
    }

    fn score(n: usize, scores: &[f32], parents: &[Option<usize>]) -> f64 {
        parents
            .iter()
            .enumerate()
            .filter_map(|(j, p)| p.map(|i| scores[i * n + j] as f64))
            .sum()
    }

    #[test]
    fn a_chain_and_a_star_are_recovered() {
        // 0 → 1 → 2 scores high, everything else low.
        let mut s = vec![0.1f32; 9];
        s[1] = 0.9; // 0 → 1
        s[5] = 0.9; // 1 → 2
        assert_eq!(
            max_spanning_arborescence(3, &s),
            vec![None, Some(0), Some(1)]
        );
        // A body (node 2) holding three parts.
        let n = 4;
        let mut s = vec![0.05f32; n * n];
        for j in [0, 1, 3] {
            s[2 * n + j] = 0.95;
        }
        assert_eq!(
            max_spanning_arborescence(n, &s),
            vec![Some(2), Some(2), None, Some(2)]
        );
    }

    #[test]
    fn a_tempting_cycle_is_broken() {
        // 1 ↔ 2 both score 0.9, which greedy parent picking would turn into a cycle.
        let n = 3;
        let edge = |i: usize, j: usize| i * n + j;
        let mut s = vec![0.0f32; n * n];
        s[edge(1, 2)] = 0.9;
        s[edge(2, 1)] = 0.9;
        s[edge(0, 1)] = 0.5;
        s[edge(0, 2)] = 0.2;
        let parents = max_spanning_arborescence(n, &s);
        assert_eq!(parents, vec![None, Some(0), Some(1)]);
    }

    /// The best tree over every root, found by running Edmonds once per root: what the virtual root replaces.
    fn every_root_in_turn(n: usize, scores: &[f32]) -> f64 {
        (0..n)
            .filter_map(|root| {
                let edges: Vec<(usize, usize, f64)> = (0..n)
                    .flat_map(|i| (0..n).map(move |j| (i, j)))
                    .filter(|&(i, j)| i != j && j != root && scores[i * n + j].is_finite())
                    .map(|(i, j)| (i, j, scores[i * n + j] as f64))
                    .collect();
                let chosen = edmonds(n, root, &edges)?;
                Some(chosen.iter().map(|&e| edges[e].2).sum::<f64>())
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn one_virtual_root_matches_every_root_tried_in_turn() {
        let mut state = 777u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f32 / (1u64 << 31) as f32
        };
        for n in [6, 9, 14, 25] {
            for _ in 0..10 {
                // Logit-like scores, some edges impossible.
                let s: Vec<f32> = (0..n * n)
                    .map(|_| match next() {
                        x if x < 0.1 => f32::NEG_INFINITY,
                        x => (x - 0.5) * 20.0,
                    })
                    .collect();
                let parents = max_spanning_arborescence(n, &s);
                let want = every_root_in_turn(n, &s);
                if want == f64::NEG_INFINITY {
                    assert!(parents.iter().all(Option::is_none));
                } else {
                    assert_eq!(parents.iter().filter(|p| p.is_none()).count(), 1);
                    let got = score(n, &s, &parents);
                    assert!(
                        (got - want).abs() < 1e-6 * want.abs().max(1.0),
                        "n = {n}: {got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn no_spanning_tree_leaves_every_node_without_a_parent() {
        // Node 2 can be reached by no edge, and no tree rooted at 2 reaches 0 and 1 either: 2 has no edge out.
        let inf = f32::NEG_INFINITY;
        let s = [inf, 1.0, inf, 1.0, inf, inf, inf, inf, inf];
        assert_eq!(max_spanning_arborescence(3, &s), vec![None; 3]);
    }

    #[test]
    fn it_matches_brute_force_on_random_graphs() {
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f32 / (1u64 << 31) as f32
        };
        // Up to 7 nodes, where contracted cycles leave parallel edges between components at more than one level.
        for n in 2..=7 {
            for _ in 0..if n <= 5 { 40 } else { 10 } {
                let s: Vec<f32> = (0..n * n).map(|_| next()).collect();
                let parents = max_spanning_arborescence(n, &s);
                assert_eq!(parents.iter().filter(|p| p.is_none()).count(), 1);
                let got = score(n, &s, &parents);
                assert!(
                    (got - brute_force(n, &s)).abs() < 1e-6,
                    "n = {n}: {got} vs brute force"
                );
            }
        }
    }
}

use super::*;
use nalgebra::{DMatrix, DVector, Vector1, Vector3};

fn table() -> (Vec<f64>, Vec<Vector3<f64>>) {
    let times = vec![0.0, 0.7, 1.9, 2.4, 3.8, 4.5];
    let values = vec![
        Vector3::new(0.0, 1.0, -0.5),
        Vector3::new(0.4, 0.2, 0.3),
        Vector3::new(1.5, -0.6, 0.9),
        Vector3::new(1.2, 0.1, 0.2),
        Vector3::new(-0.3, 0.8, 0.0),
        Vector3::new(0.5, 0.5, 1.1),
    ];
    (times, values)
}

/// An independent solution: all 10 monomial coefficients of every segment (in the local
/// real time τ = t − t_i) as unknowns, the cost's Hessian, the interpolation, continuity
/// and end conditions as equality constraints, one dense KKT system. Returns the
/// coefficients per segment and the cost.
fn dense_solution(times: &[f64], values: &[f64], stops: &[bool]) -> (Vec<[f64; 10]>, f64) {
    let ns = times.len() - 1;
    let nu = 10 * ns;
    let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
    // derivative k of segment g at τ as a row
    let drow = |g: usize, k: usize, tau: f64| -> Vec<(usize, f64)> {
        (k..10).map(|m| (10 * g + m, FALLING[m][k] * tau.powi((m - k) as i32))).collect()
    };
    for g in 0..ns {
        let dt = times[g + 1] - times[g];
        rows.push((drow(g, 0, 0.0), values[g]));
        rows.push((drow(g, 0, dt), values[g + 1]));
        if g + 1 < ns {
            for k in 1..5 {
                let mut r = drow(g, k, dt);
                r.extend(drow(g + 1, k, 0.0).into_iter().map(|(j, v)| (j, -v)));
                rows.push((r, 0.0));
            }
        }
    }
    for k in 1..5 {
        rows.push((drow(0, k, 0.0), 0.0));
        rows.push((drow(ns - 1, k, times[ns] - times[ns - 1]), 0.0));
    }
    let interior_stops = (1..ns).filter(|&i| stops.get(i).copied().unwrap_or(false)).count();
    for i in (1..ns).filter(|&i| stops.get(i).copied().unwrap_or(false)) {
        for k in 1..5 {
            rows.push((drow(i, k, 0.0), 0.0));
        }
    }
    let nc = rows.len();
    assert_eq!(nc + 4 * (ns - 1 - interior_stops), nu, "constraint count");
    let mut kkt = DMatrix::<f64>::zeros(nu + nc, nu + nc);
    let mut rhs = DVector::<f64>::zeros(nu + nc);
    for g in 0..ns {
        let dt = times[g + 1] - times[g];
        for a in 4..10 {
            for b in 4..10 {
                let h = FALLING[a][4] * FALLING[b][4] * dt.powi((a + b - 7) as i32) / (a + b - 7) as f64;
                kkt[(10 * g + a, 10 * g + b)] = 2.0 * h;
            }
        }
    }
    for (c, (r, v)) in rows.iter().enumerate() {
        for &(j, a) in r {
            kkt[(nu + c, j)] += a;
            kkt[(j, nu + c)] += a;
        }
        rhs[nu + c] = *v;
    }
    let sol = kkt.lu().solve(&rhs).expect("KKT system solvable");
    let coeffs: Vec<[f64; 10]> = (0..ns).map(|g| std::array::from_fn(|m| sol[10 * g + m])).collect();
    let mut cost = 0.0;
    for g in 0..ns {
        let dt = times[g + 1] - times[g];
        for a in 4..10 {
            for b in 4..10 {
                cost += coeffs[g][a] * coeffs[g][b] * FALLING[a][4] * FALLING[b][4] * dt.powi((a + b - 7) as i32) / (a + b - 7) as f64;
            }
        }
    }
    (coeffs, cost)
}

/// (a) The interior derivatives 1..=4 and the cost against the dense KKT solution.
#[test]
fn matches_the_dense_kkt_solution() {
    let (times, values) = table();
    let s = MinSnap::new(&times, &values).unwrap();
    let cost = s.snap_cost();
    for d in 0..3 {
        let axis: Vec<f64> = values.iter().map(|v| v[d]).collect();
        let (coeffs, dense_cost) = dense_solution(&times, &axis, &[]);
        assert!((cost[d] - dense_cost).abs() <= 1e-8 * dense_cost, "axis {d}: cost {} vs {dense_cost}", cost[d]);
        for i in 1..times.len() - 1 {
            let e = s.eval_all(times[i]);
            for k in 1..5 {
                let dense = coeffs[i][k] * FALLING[k][k];
                let scale = (0..times.len() - 1).map(|g| (coeffs[g][k] * FALLING[k][k]).abs()).fold(0.0, f64::max);
                assert!((e[k][d] - dense).abs() <= 1e-8 * scale, "axis {d} knot {i} derivative {k}: {} vs {dense}", e[k][d]);
            }
        }
    }
}

/// Stops (rest at chosen interior knots) against the dense solution with those rests as
/// extra constraints.
#[test]
fn stops_match_the_dense_kkt_solution() {
    let (times, values) = table();
    let stops = [false, false, true, false, true, false];
    let s = MinSnap::with_stops(&times, &values, &stops).unwrap();
    let cost = s.snap_cost();
    assert!(cost[0] > MinSnap::new(&times, &values).unwrap().snap_cost()[0]);
    for d in 0..3 {
        let axis: Vec<f64> = values.iter().map(|v| v[d]).collect();
        let (coeffs, dense_cost) = dense_solution(&times, &axis, &stops);
        assert!((cost[d] - dense_cost).abs() <= 1e-8 * dense_cost, "axis {d}: cost {} vs {dense_cost}", cost[d]);
        for i in 1..times.len() - 1 {
            let (l, r) = s.knot_limits(i);
            let (l, r) = (l.unwrap(), r.unwrap());
            for k in 1..5 {
                let dense = coeffs[i][k] * FALLING[k][k];
                let scale = (0..times.len() - 1).map(|g| (coeffs[g][k] * FALLING[k][k]).abs()).fold(0.0, f64::max);
                assert!((r[k][d] - dense).abs() <= 1e-8 * scale, "axis {d} knot {i} derivative {k}: {} vs {dense}", r[k][d]);
                assert!((l[k][d] - r[k][d]).abs() <= 1e-9 * scale);
                if stops[i] {
                    assert_eq!(r[k][d], 0.0);
                }
            }
        }
    }
}

/// (b) Every derivative against central differences of the next lower one.
#[test]
fn derivatives_match_finite_differences() {
    let (times, values) = table();
    let s = MinSnap::new(&times, &values).unwrap();
    let h = 1e-5;
    let samples: Vec<f64> = (0..200).map(|j| 0.01 + 4.48 * j as f64 / 199.0).collect();
    let mut scale = [0.0f64; 5];
    for &t in &samples {
        let e = s.eval_all(t);
        for k in 0..5 {
            scale[k] = scale[k].max(e[k].amax());
        }
    }
    for &t in &samples {
        if times.iter().any(|&tk| (t - tk).abs() < 2.0 * h) {
            continue;
        }
        let (a, e, b) = (s.eval_all(t - h), s.eval_all(t), s.eval_all(t + h));
        for k in 1..5 {
            let fd = (b[k - 1] - a[k - 1]) / (2.0 * h);
            let err = (fd - e[k]).amax();
            assert!(err <= 1e-7 * scale[k], "t {t} derivative {k}: error {err}, scale {}", scale[k]);
        }
    }
}

/// (c) Continuity of derivatives 0..=4 at every knot (left vs right limit) and interpolation.
#[test]
fn continuous_at_knots_and_interpolating() {
    let (times, values) = table();
    let s = MinSnap::new(&times, &values).unwrap();
    let n = times.len();
    let mut scale = [0.0f64; 5];
    for i in 0..n {
        let (l, r) = s.knot_limits(i);
        for e in [l, r].into_iter().flatten() {
            for k in 0..5 {
                scale[k] = scale[k].max(e[k].amax());
            }
        }
    }
    for i in 0..n {
        let hold = s.eval_all(if i == 0 { times[0] - 1.0 } else { times[n - 1] + 1.0 });
        let (l, r) = s.knot_limits(i);
        // the hold outside is the missing side at the ends
        let (l, r) = (l.unwrap_or(hold), r.unwrap_or(hold));
        for k in 0..5 {
            let err = (l[k] - r[k]).amax();
            assert!(err <= 1e-9 * scale[k], "knot {i} derivative {k}: left {} right {}", l[k], r[k]);
        }
        assert_eq!(s.eval_all(times[i])[0], values[i], "knot {i}");
        assert!((l[0] - values[i]).amax() <= 1e-12 * scale[0]);
    }
}

/// (d) Two knots: the rest-to-rest smoothstep y0 + (y1 − y0)(126s⁵ − 420s⁶ + 540s⁷ − 315s⁸ + 70s⁹).
#[test]
fn two_knots_are_the_degree_9_smoothstep() {
    let (t0, dt) = (0.5, 2.0);
    let s = MinSnap::new(&[t0, t0 + dt], &[Vector1::new(0.0), Vector1::new(1.0)]).unwrap();
    let c = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
    for j in 0..=20 {
        let u = j as f64 / 20.0;
        let e = s.eval_all(t0 + u * dt);
        for k in 0..5 {
            let exact: f64 = (k..10).map(|m| c[m] * FALLING[m][k] * u.powi((m - k) as i32)).sum::<f64>() / dt.powi(k as i32);
            assert!((e[k][0] - exact).abs() < 1e-12 * (1.0 + exact.abs()), "s {u} derivative {k}: {} vs {exact}", e[k][0]);
        }
    }
    // the numbers of docs/spec/trajectory.md: 0 → 1 over 2 s
    let mid = s.eval_all(t0 + 1.0);
    assert!((mid[0][0] - 0.5).abs() < 1e-15 && (mid[1][0] - 1.23046875).abs() < 1e-14 && (mid[3][0] + 9.84375).abs() < 1e-12);
    let q = s.eval_all(t0 + 0.5);
    let expect = [0.04892730712890625, 0.3893280029296875, 2.076416015625, 4.15283203125, -27.685546875];
    for k in 0..5 {
        assert!((q[k][0] - expect[k]).abs() < 1e-12 * (1.0 + expect[k].abs()), "derivative {k}: {}", q[k][0]);
    }
    assert!((s.snap_cost()[0] - 14175.0 / 11.0).abs() < 1e-9);
}

#[test]
fn holds_outside_and_single_knot() {
    let (times, values) = table();
    let s = MinSnap::new(&times, &values).unwrap();
    let before = s.eval_all(-3.0);
    let after = s.eval_all(9.0);
    assert_eq!(before[0], values[0]);
    assert_eq!(after[0], values[5]);
    assert!(before[1..].iter().chain(&after[1..]).all(|v| v.amax() == 0.0));
    assert_eq!(s.eval_all(f64::NAN)[0], values[0]);
    let one = MinSnap::new(&[1.0], &[Vector1::new(2.5)]).unwrap();
    for t in [0.0, 1.0, 2.0] {
        let e = one.eval_all(t);
        assert_eq!(e[0][0], 2.5);
        assert!(e[1..].iter().all(|v| v[0] == 0.0));
    }
    assert_eq!(one.snap_cost()[0], 0.0);
}

#[test]
fn rejects_bad_tables() {
    let v = |x: f64| Vector1::new(x);
    assert_eq!(MinSnap::<1>::new(&[], &[]).unwrap_err().knot, 0);
    assert!(MinSnap::new(&[0.0, 1.0], &[v(0.0)]).unwrap_err().message.contains("values"));
    let e = MinSnap::new(&[0.0, 1.0, 1.0], &[v(0.0), v(1.0), v(2.0)]).unwrap_err();
    assert_eq!(e.knot, 2);
    assert!(e.message.contains("not after"));
    let e = MinSnap::new(&[0.0, 1.0, 2.0], &[v(0.0), v(f64::NAN), v(2.0)]).unwrap_err();
    assert_eq!(e.knot, 1);
    assert!(e.to_string().starts_with("knot 1: non-finite"));
}

/// Widely different segment durations (a 0.05 s step next to a 20 s leg) still give a C⁴
/// interpolant to rounding.
#[test]
fn disparate_durations() {
    let times = [0.0, 0.05, 1.05, 21.05, 21.55];
    let values: Vec<Vector1<f64>> = [0.0, 0.01, 1.0, -2.0, 0.0].iter().map(|&x| Vector1::new(x)).collect();
    let s = MinSnap::new(&times, &values).unwrap();
    for (i, &t) in times.iter().enumerate() {
        assert!((s.eval_all(t)[0][0] - values[i][0]).abs() < 1e-12);
        if let (Some(l), Some(r)) = s.knot_limits(i) {
            for k in 0..5 {
                assert!((l[k][0] - r[k][0]).abs() <= 1e-9 * (1.0 + r[k][0].abs()), "knot {i} derivative {k}");
            }
        }
    }
}

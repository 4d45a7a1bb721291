//! Finite-difference checks of every backward pass: each layer type alone (stride and padding included),
//! the losses, and a small encoder–decoder stack under the MSE loss.

use super::*;
use splitmix::SplitMix64;

fn random(n: usize, rng: &mut SplitMix64, away_from_zero: bool) -> Vec<f32> {
    (0..n)
        .map(|_| {
            let v = rng.symmetric_f32(1.0);
            if away_from_zero {
                v.signum() * (0.2 + v.abs())
            } else {
                v
            }
        })
        .collect()
}

/// A loss of the network output: its value and its gradient at the output.
type Loss<'a> = &'a dyn Fn(&[f32]) -> (f64, Vec<f32>);

/// Loss of `net` on `x`.
fn loss_of(net: &Net, x: &[f32], loss: Loss) -> f64 {
    loss(&net.forward_range(x, 0..net.layers().len())).0
}

/// Compares analytic parameter and input gradients with central differences (step `h`).
fn check(mut net: Net, x: Vec<f32>, loss: Loss, h: f32, tol: f64) {
    let acts = net.forward_all(&x);
    let mut grad = vec![0.0; net.params.len()];
    let dx = net.backward(&acts, loss(acts.last().unwrap()).1, &mut grad);
    let numeric = |f: &mut dyn FnMut(f32) -> f64| (f(h) - f(-h)) / (2.0 * f64::from(h));
    for (i, &a) in grad.iter().enumerate() {
        let p0 = net.params[i];
        let n = numeric(&mut |d| {
            net.params[i] = p0 + d;
            let l = loss_of(&net, &x, loss);
            net.params[i] = p0;
            l
        });
        let a = f64::from(a);
        assert!((a - n).abs() <= tol * (1.0 + n.abs()), "parameter {i}: analytic {a}, numeric {n}");
    }
    for i in 0..x.len() {
        let mut xi = x.clone();
        let n = numeric(&mut |d| {
            xi[i] = x[i] + d;
            loss_of(&net, &xi, loss)
        });
        let a = f64::from(dx[i]);
        assert!((a - n).abs() <= tol * (1.0 + n.abs()), "input {i}: analytic {a}, numeric {n}");
    }
}

/// A fixed random linear functional of the output: exact under finite differences of linear layers.
fn projection(n: usize, seed: u64) -> impl Fn(&[f32]) -> (f64, Vec<f32>) {
    let c = random(n, &mut SplitMix64::new(seed), false);
    move |y: &[f32]| (y.iter().zip(&c).map(|(a, b)| f64::from(a * b)).sum(), c.clone())
}

fn check_layer(layer: Layer, input: Shape, seed: u64) {
    let net = Net::new(vec![layer], input, seed).unwrap();
    let (c, t) = net.shape_after(1);
    let x = random(input.0 * input.1, &mut SplitMix64::new(seed + 1), true);
    check(net, x, &projection(c * t, seed + 2), 1e-2, 2e-3);
}

#[test]
fn conv1d() {
    check_layer(Layer::Conv1d(Conv { cin: 3, cout: 4, kernel: 3, stride: 1, padding: 0 }), (3, 7), 1);
    check_layer(Layer::Conv1d(Conv { cin: 2, cout: 3, kernel: 4, stride: 2, padding: 1 }), (2, 9), 2);
}

#[test]
fn conv_transpose1d() {
    check_layer(
        Layer::ConvTranspose1d(Conv { cin: 3, cout: 2, kernel: 3, stride: 1, padding: 0 }),
        (3, 5),
        3,
    );
    check_layer(
        Layer::ConvTranspose1d(Conv { cin: 2, cout: 3, kernel: 4, stride: 2, padding: 1 }),
        (2, 4),
        4,
    );
}

#[test]
fn linear_leaky_relu_and_reshape() {
    check_layer(Layer::Linear { cin: 6, cout: 4 }, (2, 3), 5);
    check_layer(Layer::LeakyRelu { slope: 0.2 }, (3, 4), 6);
    check_layer(Layer::Reshape { channels: 3 }, (6, 1), 7);
}

#[test]
fn losses() {
    let net = Net::new(vec![Layer::Linear { cin: 4, cout: 3 }], (4, 1), 8).unwrap();
    let target = random(3, &mut SplitMix64::new(9), false);
    let x = random(4, &mut SplitMix64::new(10), false);
    check(net.clone(), x.clone(), &|y: &[f32]| mse(y, &target, 2.0), 1e-2, 2e-3);
    check(net, x, &|y: &[f32]| cross_entropy(y, 1, 2.0), 1e-2, 2e-3);
}

#[test]
fn encoder_decoder_stack_under_mse() {
    let conv = |cin, cout, kernel, stride| Conv { cin, cout, kernel, stride, padding: 0 };
    let layers = vec![
        Layer::Conv1d(conv(2, 3, 3, 1)),
        Layer::LeakyRelu { slope: 0.2 },
        Layer::Conv1d(conv(3, 2, 4, 2)),
        Layer::Linear { cin: 6, cout: 3 },
        Layer::LeakyRelu { slope: 0.2 },
        Layer::Linear { cin: 3, cout: 8 },
        Layer::Reshape { channels: 2 },
        Layer::ConvTranspose1d(conv(2, 3, 3, 1)),
        Layer::LeakyRelu { slope: 0.2 },
        Layer::Conv1d(conv(3, 2, 3, 1)),
    ];
    let net = Net::new(layers, (2, 10), 11).unwrap();
    assert_eq!(net.shape_after(net.layers().len()), (2, 4));
    let x = random(20, &mut SplitMix64::new(12), false);
    let target = random(8, &mut SplitMix64::new(13), false);
    // A small step keeps LeakyReLU kinks out of the differences; f32 rounding sets the tolerance.
    check(net, x, &|y: &[f32]| mse(y, &target, 1.0), 2e-3, 1e-2);
}

#[test]
fn batch_gradient_is_the_sum_of_sample_gradients() {
    let net = Net::new(vec![Layer::Linear { cin: 3, cout: 2 }], (3, 1), 14).unwrap();
    let xs: Vec<Vec<f32>> = (0..19).map(|i| random(3, &mut SplitMix64::new(100 + i), false)).collect();
    let inputs: Vec<&[f32]> = xs.iter().map(Vec::as_slice).collect();
    let target = [0.5f32, -0.5];
    let (loss, grad) = net.batch_gradient(&inputs, |_, y| mse(y, &target, 1.0));
    let mut expected = vec![0.0; grad.len()];
    let mut expected_loss = 0.0;
    for x in &xs {
        let acts = net.forward_all(x);
        let (l, dy) = mse(acts.last().unwrap(), &target, 1.0);
        expected_loss += l;
        net.backward(&acts, dy, &mut expected);
    }
    assert!((loss - expected_loss).abs() < 1e-9);
    assert!(grad.iter().zip(&expected).all(|(a, b)| (a - b).abs() < 1e-5));
}

// Opacity and optical depth in f32 where their closed forms cancel (a
// sub-step's or a thin piece's opacity is often below 10⁻⁴): −ln(1 − a),
// 1 − e^(−τ) by their series below 10⁻², and the share of a constant
// piece of optical depth τ that lies toward its back end,
// 1/τ − 1/(e^τ − 1) = ½ − τ/12 + τ³/720 − … (the series below τ = 1).

float optical_depth(float a) {
    return a < 1e-2 ? a * (1.0 + a * (0.5 + a * (1.0 / 3.0 + a * 0.25))) : -log(max(1.0 - a, 1e-7));
}

float one_minus_exp(float tau) {
    return tau < 1e-2 ? tau * (1.0 - tau * (0.5 - tau / 6.0)) : 1.0 - exp(-tau);
}

float back_weight(float tau) {
    return tau < 1.0 ? 0.5 - tau / 12.0 + tau * tau * tau / 720.0 : 1.0 / tau - 1.0 / (exp(tau) - 1.0);
}

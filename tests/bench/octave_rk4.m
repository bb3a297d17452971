% octave_rk4.m — the baseline for the plant benchmark: the x525 equations written as
% a plain RK4 loop in GNU Octave, the way a student would write them (Euler angles,
% the rotation matrix rebuilt from sin/cos in every derivative call, a function per
% derivative), flying what build/bench/bench_plant flies: 1 kHz physics from hover at
% 10 m, a small altitude loop, a roll/pitch differential that flips every 100 steps.
% Motor lag, linear and rotational drag, ground contact, as in server/plant.c.
% Usage: octave --no-gui --quiet tests/bench/octave_rk4.m [STEPS [RUNS]]
1;

function dx = f(x, cmd, P)
  % x: position (NED) 1:3, velocity 4:6, roll pitch yaw 7:9, body rates 10:12,
  % rotor speeds 13:16
  phi = x(7); th = x(8); psi = x(9);
  w = x(13:16);
  w2 = w .^ 2;
  T = P.k * sum(w2);
  cph = cos(phi); sph = sin(phi); cth = cos(th); sth = sin(th); cps = cos(psi); sps = sin(psi);
  R = [cth*cps, sph*sth*cps - cph*sps, cph*sth*cps + sph*sps;
       cth*sps, sph*sth*sps + cph*cps, cph*sth*sps - sph*cps;
       -sth,    sph*cth,               cph*cth];
  v = x(4:6);
  acc = [0; 0; P.g] + R * [0; 0; -T] / P.m - P.drag_lin / P.m * v;
  tau = [-P.y' * (P.k * w2); P.x' * (P.k * w2); P.spin' * (P.b * w2)];
  om = x(10:12);
  I = [P.Ix; P.Iy; P.Iz];
  om_dot = (tau - cross(om, I .* om) - P.drag_rot * om) ./ I;
  E = [1, sph*tan(th), cph*tan(th);
       0, cph,         -sph;
       0, sph/cth,     cph/cth];
  dx = [v; acc; E * om; om_dot; (cmd - w) / P.tau];
end

function x = rk4_step(x, cmd, P, h)
  k1 = f(x, cmd, P);
  k2 = f(x + h/2 * k1, cmd, P);
  k3 = f(x + h/2 * k2, cmd, P);
  k4 = f(x + h * k3, cmd, P);
  x = x + h/6 * (k1 + 2*k2 + 2*k3 + k4);
  if x(3) > 0          % below the ground: back on it, at rest, level
    x(3) = 0; x(4:6) = 0; x(7:8) = 0; x(10:12) = 0;
  end
end

args = argv();
steps = 20000; runs = 3;
if numel(args) >= 1, steps = str2double(args{1}); end
if numel(args) >= 2, runs = str2double(args{2}); end

P.m = 1.3983; P.g = 9.80665; P.Ix = 0.01827; P.Iy = 0.01827; P.Iz = 0.03517;
P.k = 1.4207e-05; P.b = 2.3495e-07; P.tau = 0.04; P.drag_lin = 0.25; P.drag_rot = 0.01;
a = 0.212132;
P.x = [a; -a; a; -a]; P.y = [a; -a; -a; a]; P.spin = [1; 1; -1; -1];
hover = sqrt(P.m * P.g / (4 * P.k));
h = 0.001;
rates = zeros(runs, 1);
for r = 1:runs
  x = [0; 0; -10; 0; 0; 0; 0; 0; 0; 0; 0; 0; hover; hover; hover; hover];
  t0 = tic;
  for n = 0:steps-1
    u = hover + 20 * (10 - (-x(3))) - 10 * (-x(6));
    if mod(floor(n / 100), 2) == 1, d = 2; else d = -2; end
    x = rk4_step(x, [u + d; u + d; u - d; u - d], P, h);
  end
  rates(r) = steps / toc(t0);
end
printf('octave RK4 (x525, plain loop): %.0f steps/s median of %d x %d steps (final alt %.3f m)\n', ...
       median(rates), runs, steps, -x(3));

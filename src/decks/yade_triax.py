# -*- coding: utf-8 -*-
@@HEADER@@
#
# Run (from this folder; YADE writes its files into the current directory):
#     yade -n -x -j1 triax.py > yade.log 2>&1
# Reads  spheres.txt (x y z r [m], line k = rockdem particle k = YADE body k) and
#        bonds.txt   (i j kn_bond ks_bond kn_linear ks_linear area tensile_strength cohesion: rockdem's own
#                     per-bond constants, after its physical effects).
# Writes curve.csv   (rockdem's curve.csv columns: strains and stresses compression positive, MPa),
#        cracks_yade.txt (JCFpm crack file: iter time x y z type(1 tensile, 2 shear) size n nrg onJnt),
#        status.json (state, stop reason, step counts, crack counts, wall clock).
import json
import math
import os
import sys
import time

from yade import utils

# ---------------------------------------------------------------- parameters (written by rockdem)
@@PARAMS@@
# ---------------------------------------------------------------- end of parameters

HERE = os.getcwd()
T_START = time.time()
STATUS = {'engine': 'yade', 'deck': NAME, 'rockdem_version': ROCKDEM_VERSION, 'state': 'starting'}


def fpath(name):
	return os.path.join(HERE, name)


def write_status(**kw):
	STATUS.update(kw)
	STATUS['wall_clock_s'] = time.time() - T_START
	STATUS['iter'] = O.iter
	tmp = fpath('status.json.tmp')
	with open(tmp, 'w') as f:
		json.dump(STATUS, f, indent=1, sort_keys=True)
	os.replace(tmp, fpath('status.json'))


def fail(msg):
	write_status(state='failed', error=msg)
	print('ROCKDEM-DECK ERROR: ' + msg)
	sys.stdout.flush()
	O.pause()


def read_rows(name, ncol):
	rows = []
	with open(fpath(name)) as f:
		for line in f:
			line = line.strip()
			if not line or line.startswith('#'):
				continue
			v = line.split()
			if len(v) != ncol:
				raise ValueError('%s: expected %d columns, got %d: %r' % (name, ncol, len(v), line))
			rows.append(v)
	return rows


# ---------------------------------------------------------------- materials
# Spheres: JCFpmMat. young/poisson only matter for contacts that Ip2 creates itself (walls, and
# sphere pairs that touch for the first time); bonded pairs get rockdem's constants below.
# Walls: FrictMat, 1e6 x stiffer, so that Ip2_FrictMat's harmonic mean gives
# kn = 2 E R = pi R E* = rockdem's wall contact (assign::wall_contact), ks = kn * poisson = kn / kappa*.
rock = O.materials.append(
        JCFpmMat(
                young=SPHERE_YOUNG,
                poisson=1.0 / CONTACT_KAPPA,
                frictionAngle=math.atan(FRICTION),
                residualFrictionAngle=math.atan(FRICTION),
                density=DENSITY,
                tensileStrength=BOND_TENSILE_STRENGTH,  # > 0 or Ip2 makes no cohesive contact; FnMax, FsMax set per bond
                cohesion=BOND_COHESION,
                label='rock'
        )
)
wallmat = O.materials.append(
        FrictMat(young=1e6 * SPHERE_YOUNG, poisson=1.0 / CONTACT_KAPPA, frictionAngle=math.atan(WALL_FRICTION), density=DENSITY, label='wall')
)

# ---------------------------------------------------------------- bodies
spheres = [tuple(float(x) for x in r) for r in read_rows('spheres.txt', 4)]
NS = len(spheres)
O.bodies.append([utils.sphere((x, y, z), r, material=rock) for x, y, z, r in spheres])
RADII = [r for _, _, _, r in spheres]

bot = O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=1, material=wallmat))
top = O.bodies.append(utils.wall((0, 0, HEIGHT), axis=2, sense=-1, material=wallmat))

# Lateral boundary: a polygon of SLEEVE_SEGMENTS planar segments (2 facets each) whose apothem is
# RADIUS, spanning -0.25 H .. 1.25 H.
#   LATERAL = 'sleeve': rigid; every step all segments move radially with one speed from the same servo
#     law as rockdem's cylinder sleeve (rockdem walls.rs), so this is rockdem's boundary up to the
#     polygon (stress = sum of normal forces / (perimeter x H)).
#   LATERAL = 'facets': examples/concrete/triax.py: each facet is a free body (x, y translation only)
#     pushed inwards with SIGMA3 x area every step: a segmented flexible membrane (no servo).
NSEG = SLEEVE_SEGMENTS
TANP = math.tan(math.pi / NSEG)
DIRS = [Vector3(math.cos(2 * math.pi * k / NSEG), math.sin(2 * math.pi * k / NSEG), 0) for k in range(NSEG)]
FACETS = []  # (body id, segment index)
z_lo, z_hi = -0.25 * HEIGHT, 1.25 * HEIGHT
rv = RADIUS / math.cos(math.pi / NSEG)
for k in range(NSEG):
	a0, a1 = 2 * math.pi * (k - 0.5) / NSEG, 2 * math.pi * (k + 0.5) / NSEG
	p0 = Vector3(rv * math.cos(a0), rv * math.sin(a0), 0)
	p1 = Vector3(rv * math.cos(a1), rv * math.sin(a1), 0)
	v1, v2 = p0 + Vector3(0, 0, z_lo), p1 + Vector3(0, 0, z_lo)
	v3, v4 = p1 + Vector3(0, 0, z_hi), p0 + Vector3(0, 0, z_hi)
	for tri in ((v1, v2, v3), (v1, v3, v4)):
		fid = O.bodies.append(utils.facet(tri, material=wallmat, fixed=(LATERAL == 'sleeve')))
		FACETS.append((fid, k))
FACET_IDS = [fid for fid, _ in FACETS]
if LATERAL == 'facets':
	m_mean = sum(O.bodies[i].state.mass for i in range(NS)) / NS
	for fid, _ in FACETS:
		b = O.bodies[fid]
		b.state.mass = m_mean
		b.state.blockedDOFs = 'XYZz'
	FACET_AREA = {fid: O.bodies[fid].shape.area for fid, _ in FACETS}

# ---------------------------------------------------------------- engines
O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb(), Bo1_Facet_Aabb()], verletDist=VERLET_DIST, label='collider'),
        InteractionLoop(
                [Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom()],
                [Ip2_JCFpmMat_JCFpmMat_JCFpmPhys(cohesiveTresholdIteration=1, label='ip2'),
                 Ip2_FrictMat_FrictMat_FrictPhys()],
                [Law2_ScGeom_JCFpmPhys_JointedCohesiveFrictionalPM(recordCracks=True, Key='yade', label='law'),
                 Law2_ScGeom_FrictPhys_CundallStrack()],
        ),
        PyRunner(iterPeriod=1, command='control()', label='controller'),
        NewtonIntegrator(damping=DAMPING, gravity=(0, 0, 0), label='newton'),
]
O.dt = DT

# ---------------------------------------------------------------- bonds: exactly rockdem's pairs
# Created explicitly at iteration 0 (cohesiveTresholdIteration = 1 makes them cohesive), then no new
# contact is ever cohesive. JCFpm takes initD = the penetration at its first step: bonds are
# stress-free (as rockdem's parallel bond).
BONDS = {}
for r in read_rows('bonds.txt', 9):
	i, j = int(r[0]), int(r[1])
	BONDS[(i, j)] = tuple(float(x) for x in r[2:])


def pair_key(inter):
	return (min(inter.id1, inter.id2), max(inter.id1, inter.id2))


def bond_constants(key, touching):
	"""JCFpm kn, ks, FnMax, FsMax, tan(phi) of one intact bond (see the header for the mapping)."""
	kb, ksb, kl, ksl, area, tensile, cohesion = BONDS[key]
	kn = kb + kl if touching else kb
	if SHEAR_MATCH == 'both' and touching:
		ks = ksb + ksl
	else:
		ks = ksb
	fnmax = tensile * area
	if TENSION_MATCH == 'extension':
		fnmax *= kn / kb
	fsmax = cohesion * area * ks / ksb
	tanphi = BOND_TAN_PHI * (ks / ksb) * (kb / kn)
	return kn, ks, fnmax, fsmax, tanphi


def apply_bond(inter, touching, keep_force):
	ph = inter.phys
	kn, ks, fnmax, fsmax, tanphi = bond_constants(pair_key(inter), touching)
	if keep_force and kn != ph.kn:
		# keep the current normal force: Fn = kn (pen - initD)
		pen = inter.geom.penetrationDepth
		fn = ph.kn * (pen - ph.initD)
		ph.initD = pen - fn / kn
	ph.kn, ph.ks, ph.FnMax, ph.FsMax, ph.tanFrictionAngle = kn, ks, fnmax, fsmax, tanphi


n_touch0 = 0
for (i, j) in sorted(BONDS):
	inter = utils.createInteraction(i, j)
	if not isinstance(inter.phys, JCFpmPhys) or not inter.phys.isCohesive:
		raise RuntimeError('bond (%d, %d) was not created cohesive (%s)' % (i, j, type(inter.phys).__name__))
	touching = inter.geom.penetrationDepth > 0
	n_touch0 += touching
	apply_bond(inter, touching, False)
ip2.cohesiveTresholdIteration = 0  # from now on Ip2 makes ordinary frictional contacts only


def linear_constants(i, j):
	"""rockdem's linear contact (assign::sphere_contact): kn = pi r^2 E*/(R1+R2), ks = kn/kappa*."""
	ri, rj = RADII[i], RADII[j]
	r = min(ri, rj)
	kn = math.pi * r * r * CONTACT_MODULUS / (ri + rj)
	return kn, kn / CONTACT_KAPPA


def remap_unbonded():
	"""Give every non-cohesive sphere pair rockdem's linear law: broken bonds (JCFpm keeps the bond
	stiffness and friction after a shear break) and contacts Ip2 created (Ip2's 2E R1R2/(R1+R2)).
	initD = 0 makes the normal force absolute (kn x overlap), as rockdem's linear part; the shear
	force keeps the linear spring's share and is capped by the law at mu Fn on the next step."""
	n = 0
	for inter in O.interactions:
		if not inter.isReal or inter.id1 >= NS or inter.id2 >= NS:
			continue
		ph = inter.phys
		if ph.isCohesive:
			continue
		kn, ks = linear_constants(inter.id1, inter.id2)
		if ph.kn == kn and ph.initD == 0.0 and ph.tanFrictionAngle == FRICTION:
			continue
		if ph.ks > 0:
			ph.shearForce = ph.shearForce * (ks / ph.ks)
		ph.kn, ph.ks, ph.initD, ph.tanFrictionAngle, ph.FnMax, ph.FsMax = kn, ks, 0.0, FRICTION, 0.0, 0.0
		n += 1
	return n


def remap_bonds_at_loading():
	"""Re-evaluate 'touching' for every intact bond at the start of loading (rockdem's linear part of
	a bonded pair is active only while the spheres overlap), keeping each bond's current force."""
	changed = 0
	for inter in O.interactions:
		if not inter.isReal or inter.id1 >= NS or inter.id2 >= NS or not inter.phys.isCohesive:
			continue
		if pair_key(inter) not in BONDS:
			continue
		kn_before = inter.phys.kn
		apply_bond(inter, inter.geom.penetrationDepth > 0, True)
		changed += inter.phys.kn != kn_before
	return changed


# ---------------------------------------------------------------- measurement and servo
def contact_sums(ids):
	"""Sum of normal forces and normal stiffnesses of the touching contacts of these wall bodies."""
	fn = kn = 0.0
	for b in ids:
		for inter in O.interactions.withBody(b):
			if not inter.isReal:
				continue
			fn += inter.phys.normalForce.norm()
			kn += inter.phys.kn
	return fn, kn


def servo_speed(stress, target, area, ksum):
	"""rockdem's wall servo (walls.rs): inward speed alpha A/(sum kn dt) (target - stress), capped."""
	if ksum <= 0:
		return SERVO_VMAX
	v = SERVO_ALPHA * area / (ksum * DT) * (target - stress)
	return max(-SERVO_VMAX, min(SERVO_VMAX, v))


def apothem():
	if LATERAL == 'sleeve':
		fid, k = FACETS[0]
		return O.bodies[fid].state.pos.dot(DIRS[k])
	return sum(O.bodies[fid].state.pos.dot(DIRS[k]) for fid, k in FACETS) / len(FACETS)


S = {'phase': 'consolidating', 'checks': 0, 'cons_steps': 0}
CURVE = None


def measure():
	h = O.bodies[top].state.pos[2] - O.bodies[bot].state.pos[2]
	r = apothem()
	a_platen = NSEG * r * r * TANP
	a_lateral = 2 * NSEG * r * TANP * h
	fb, kb = contact_sums([bot])
	ft, kt = contact_sums([top])
	fs, ks = contact_sums(FACET_IDS)
	S.update(h=h, r=r, sb=fb / a_platen, st=ft / a_platen, ss=fs / a_lateral)
	return (a_platen, kb, kt), (a_lateral, ks)


def start_loading():
	S['phase'] = 'loading'
	S['h0'], S['r0'] = S['h'], S['r']
	S['load_iter'] = O.iter
	S['t0'], S['s0'] = law.nbTensCracks, law.nbShearCracks
	S['remapped_at_loading'] = remap_bonds_at_loading() if REMAP_AT_LOADING else 0
	v = 0.5 * STRAIN_RATE * S['h0']
	O.bodies[bot].state.vel = Vector3(0, 0, v)
	O.bodies[top].state.vel = Vector3(0, 0, -v)
	S['peak'], S['below_since'] = -float('inf'), None
	S['next'] = 0.0
	S['cycle'] = {'phase': 'loading', 'started': 0}
	global CURVE
	CURVE = open(fpath('curve.csv'), 'w')
	CURVE.write('step,time_s,axial_strain,lateral_strain,volumetric_strain,deviatoric_stress_mpa,'
	            'axial_stress_mpa,confining_stress_mpa,cracks_tensile,cracks_shear,unbalanced_force_ratio\n')
	write_status(state='loading', consolidation_steps=S['cons_steps'], load_start_iter=O.iter,
	             cracks_during_consolidation=law.nbTensCracks + law.nbShearCracks,
	             bonds_remapped_at_loading=S['remapped_at_loading'])
	record()
	S['next'] = RECORD_EVERY_STRAIN


def record():
	ea = (S['h0'] - S['h']) / S['h0']
	el = -(S['r'] - S['r0']) / S['r0']
	s1 = 0.5 * (S['sb'] + S['st']) / 1e6
	s3 = S['ss'] / 1e6
	q = s1 - s3
	ct, cs = law.nbTensCracks - S['t0'], law.nbShearCracks - S['s0']
	CURVE.write('%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%d,%.17g\n' %
	            (O.iter, O.time, ea, el, ea + 2 * el, q, s1, s3, ct, cs, unbalancedForce()))
	CURVE.flush()
	if q > S['peak']:
		S['peak'] = q
	return ea, q


def set_platens(sign):
	v = sign * 0.5 * STRAIN_RATE * S['h0']
	O.bodies[bot].state.vel = Vector3(0, 0, v)
	O.bodies[top].state.vel = Vector3(0, 0, -v)


def q_now():
	return 0.5 * (S['sb'] + S['st']) / 1e6 - S['ss'] / 1e6


def cycle_step(ea):
	# rockdem's unload-reload cycles (src/lab/cycles.rs): at each UNLOAD_AT strain the platens reverse
	# until q <= UNLOAD_TO x q at the reversal, then reload; past the reversal strain loading goes on
	c = S['cycle']
	if c['phase'] == 'loading':
		if c['started'] < len(UNLOAD_AT) and ea >= UNLOAD_AT[c['started']]:
			c['started'] += 1
			c.update(phase='unloading', top=ea, top_q=q_now(), last=ea)
			record()
			set_platens(-1)
			return 'turn'
		return 'load'
	if c['phase'] == 'unloading':
		if q_now() <= UNLOAD_TO * c['top_q'] or ea <= 0:
			c.update(phase='reloading', last=ea)
			record()
			set_platens(1)
			return 'turn'
	elif ea > c['top']:
		c['phase'] = 'loading'
		return 'load'
	if abs(ea - c['last']) + 1e-15 >= RECORD_EVERY_STRAIN:
		c['last'] = ea
		record()
	return 'hold'


def finish(reason):
	S['phase'] = 'done'
	CURVE.close()
	write_status(state='done', stop_reason=reason, steps=O.iter,
	             cracks_tensile=law.nbTensCracks - S['t0'], cracks_shear=law.nbShearCracks - S['s0'],
	             peak_deviatoric_stress_mpa=S['peak'])
	O.pause()


def control():
	try:
		control_step()
	except Exception as e:  # any Python error ends the run with a readable status
		import traceback
		traceback.print_exc()
		fail('%s: %s' % (type(e).__name__, e))


def control_step():
	if S['phase'] == 'done':
		return
	platen, sleeve = measure()
	consolidating = S['phase'] == 'consolidating'
	if O.iter % SERVO_EVERY == 0:
		if consolidating:
			a, kb, kt = platen
			O.bodies[bot].state.vel = Vector3(0, 0, servo_speed(S['sb'], SIGMA3, a, kb * SERVO_EVERY))
			O.bodies[top].state.vel = Vector3(0, 0, -servo_speed(S['st'], SIGMA3, a, kt * SERVO_EVERY))
		if LATERAL == 'sleeve':
			a, ks = sleeve
			vr = -servo_speed(S['ss'], SIGMA3, a, ks * SERVO_EVERY)
			for fid, k in FACETS:
				O.bodies[fid].state.vel = DIRS[k] * vr
	if LATERAL == 'facets':
		# free facets pushed inwards with sigma3 x area; only their radial motion is kept (the
		# tangential part of the contact force and of the velocity is removed), else they slide apart
		for fid, k in FACETS:
			d = DIRS[k]
			b = O.bodies[fid]
			f = O.forces.f(fid)
			# the facets span 1.5 H: push with sigma3 over the part between the platens only
			push = SIGMA3 * FACET_AREA[fid] * S['h'] / (z_hi - z_lo)
			O.forces.addF(fid, d * (f.dot(d) - push) - f)
			b.state.vel = d * b.state.vel.dot(d)
	if REMAP_EVERY > 0 and O.iter % REMAP_EVERY == 0:
		remap_unbonded()
	if consolidating:
		S['cons_steps'] += 1
		if S['cons_steps'] % CHECK_EVERY == 0:
			walls = [S['sb'], S['st'], S['ss']] if LATERAL == 'sleeve' else [S['sb'], S['st']]
			ok = all(abs(s - SIGMA3) <= CONSOLIDATION_TOLERANCE * SIGMA3 for s in walls)
			ok = ok and unbalancedForce() <= CONSOLIDATION_UFR
			S['checks'] = S['checks'] + 1 if ok else 0
			if S['checks'] >= 5:
				start_loading()
			elif S['cons_steps'] >= CONSOLIDATION_MAX_STEPS:
				fail('consolidation did not converge within %d steps (platens %.3f / %.3f MPa, lateral %.3f MPa, '
				     'unbalanced force %.3g)' % (S['cons_steps'], S['sb'] / 1e6, S['st'] / 1e6, S['ss'] / 1e6, unbalancedForce()))
		return
	ea = (S['h0'] - S['h']) / S['h0']
	if UNLOAD_AT and cycle_step(ea) != 'load':
		return
	if ea + 1e-15 < S['next']:
		return
	ea, q = record()
	S['next'] += RECORD_EVERY_STRAIN
	below = S['peak'] > 0 and q < (1 - POST_PEAK_DROP) * S['peak']
	if not below:
		S['below_since'] = None
	elif S['below_since'] is None:
		S['below_since'] = ea
	if S['below_since'] is not None and ea - S['below_since'] >= POST_PEAK_WINDOW:
		finish('post_peak_drop')
	elif ea >= MAX_AXIAL_STRAIN:
		finish('strain_limit')


write_status(state='consolidating', particles=NS, bonds=len(BONDS), bonds_touching_at_start=n_touch0, dt_s=O.dt,
             lateral=LATERAL, sleeve_segments=NSEG)
print('rockdem deck %s: %d spheres, %d bonds (%d touching), dt %.4e s' % (NAME, NS, len(BONDS), n_touch0, O.dt))
sys.stdout.flush()
O.run()
O.wait()
if STATUS['state'] not in ('done', 'failed'):
	fail('the run stopped before the test finished')
print('rockdem deck %s: %s after %d steps (%.1f s)' % (NAME, STATUS['state'], O.iter, time.time() - T_START))
sys.stdout.flush()

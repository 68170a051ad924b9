# Builds the kept corpus from a small .vdb written by `lsg convert` (a 6 mm cube at 1 mm,
# 8 leaves): hand-made mutants of each field OpenVDB trusts, then byte-flip mutants with one
# per distinct refusal (run through the new lsg).
import struct, subprocess, sys, re, os
seed = open(sys.argv[1], 'rb').read(); lsg = sys.argv[2]; out = sys.argv[3]
def put(name, b): open(f'{out}/{name}.vdb', 'wb').write(b)
def patch(b, at, v):
    b = bytearray(b); b[at:at + len(v)] = v; return bytes(b)
put('seed', seed)
hdr = bytes([2, 1])
chunks = [m.start() for m in re.finditer(re.escape(hdr), seed) if seed[m.start() + 3] == 4
          and struct.unpack_from('<q', seed, m.start() - 8)[0] == struct.unpack_from('<I', seed, m.start() + 12)[0]]
print('blosc chunks', len(chunks))
c = chunks[-1]
put('blosc-raw-72372', patch(seed, c - 8, struct.pack('<q', -72372)))
put('blosc-raw-min', patch(seed, c - 8, struct.pack('<q', -2**63)))
put('blosc-raw-zero', patch(seed, c - 8, struct.pack('<q', 0)))
put('blosc-size-huge', patch(seed, c - 8, struct.pack('<q', 2**40)))
put('blosc-size-short', patch(seed, c - 8, struct.pack('<q', 8)))
put('blosc-nbytes', patch(seed, c + 4, struct.pack('<I', 1 << 20)))
put('blosc-cbytes', patch(seed, c + 12, struct.pack('<I', 9)))
put('blosc-first-raw', patch(seed, chunks[0] - 8, struct.pack('<q', -65536)))
put('version-225', patch(seed, 8, struct.pack('<I', 225)))
put('version-221', patch(seed, 8, struct.pack('<I', 221)))
put('uuid', patch(seed, 25, b'\x00'))
n = seed.find(b'levelset') - 4
put('name-length', patch(seed, n, struct.pack('<I', 2**32 - 1)))
k = seed.find(b'class') - 8
put('metadata-count', patch(seed, k, struct.pack('<I', 0x800008)))
put('metadata-size', patch(seed, k + 4, struct.pack('<I', 0xfffffff0)))
z = seed.find(b'__delayedload')
if z > 0:
    put('delayed-load-count', patch(seed, z + 13 + 4, struct.pack('<I', 400000000)))
    put('delayed-load-bytes', patch(seed, z + 13 + 8, struct.pack('<I', 5)))
u = seed.find(b'UniformScaleMap')
if u > 0:
    put('transform', patch(seed, u, b'X'))
# The tree: buffer count 1, background, tile count, child count.
t = seed.find(struct.pack('<i', 1), u + 15 + 120)
put('buffer-count', patch(seed, t, struct.pack('<i', 2)))
put('root-children', patch(seed, t + 12, struct.pack('<I', 0x10000)))
put('root-tiles', patch(seed, t + 8, struct.pack('<I', 0x1000000)))
put('root-origin', patch(seed, t + 16, struct.pack('<i', 5)))
put('internal-masks', patch(seed, t + 28 + 4096, b'\xff\xff'))
put('truncated', seed[:len(seed) * 2 // 3])
put('zeroed-half', seed[:len(seed) // 2] + bytes(len(seed) - len(seed) // 2))
# Byte flips (the fuzz test's mutation), one per distinct refusal, and a few that read.
M = (1 << 64) - 1
def mutant(b, s0):
    s = [((s0 * 0x9e3779b97f4a7c15) & M) | 1]
    def below(n):
        x = s[0]; x ^= x >> 12; x ^= (x << 25) & M; x ^= x >> 27; s[0] = x
        return (((x * 0x2545f4914f6cdd1d) & M) >> 32) % n
    b = bytearray(b)
    for _ in range(1 + below(8)):
        i = below(len(b))
        if below(2) == 0: b[i] ^= 1 << below(8)
        else: b[i] = [0, 0xff, 0x7f, 0x80][below(4)]
    return bytes(b)
seen, ok = set(), 0
for s in range(int(sys.argv[4])):
    m = mutant(seed, s)
    open('/tmp/mine/m.vdb', 'wb').write(m)
    r = subprocess.run([lsg, 'info', '/tmp/mine/m.vdb'], capture_output=True, text=True)
    if r.returncode == 0:
        if ok < 4: put(f'flip-{s}-reads', m); ok += 1
        continue
    cls = re.sub(r'[0-9]+', 'N', r.stderr.split('m.vdb:')[-1])[:60]
    if cls not in seen:
        seen.add(cls); put(f'flip-{s}', m)
print(len(seen), 'classes')

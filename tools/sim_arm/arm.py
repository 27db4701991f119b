"""The simulated arm: a PyBullet multibody (DIRECT mode, headless) under a joint impedance
controller, stepped with a fixed time step (docs/sim_arm.md).

The models are the ones the pybullet wheel ships (pybullet_data): the KUKA LBR iiwa 14 and the
Franka Panda. Only the 7 arm joints are driven; the Panda's fingers are held where they are.
The controller runs at every sub-step, as a robot's joint controllers run faster than its
command interface:

    tau = K (q_commanded - q) - D qdot + g(q, qdot)      clipped to the model's effort limits

with g the gravity and Coriolis terms of the model's own inverse dynamics (the robot
compensates its own weight, as both real arms do). A jump in the command therefore saturates
the joint torques and the arm accelerates through the physics: a jolt, not a teleport.

Disturbances act on the physics: a push is an external force on a link (its generalized force
J^T F is what the robot's external torque estimate shows); a hold locks every joint where it is,
as a rigid obstacle would, and the torque the lock absorbs shows as external torque too.
"""
import numpy as np
import pybullet
import pybullet_data

NUM_JOINTS = 7


class Model:
    """What differs between the two arms: the file, the gains, the pose to start from."""

    def __init__(self, urdf, stiffness, damping, initial, push_link):
        self.urdf = urdf
        self.stiffness = np.array(stiffness, dtype=float)  # K [Nm/rad]
        self.damping = np.array(damping, dtype=float)  # D [Nm s/rad]
        self.initial = np.array(initial, dtype=float)  # [rad], inside the joint limits
        self.push_link = push_link


# Gains: stiff enough to track a smooth motion within about a hundredth of a radian and to
# show a push as a deflection of a few hundredths; the wrist dampings are small because the
# wrist links are light (an explicit controller at 1 ms is stable only for D dt / I < 2).
# The starting poses: elbow and wrist bent, every joint well inside its limits.
MODELS = {
    "iiwa": Model("kuka_iiwa/model.urdf",
                  stiffness=[2000, 2000, 1500, 1500, 300, 200, 50],
                  damping=[80, 80, 40, 40, 8, 4, 0.5],
                  initial=[0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0],
                  push_link="lbr_iiwa_link_7"),
    "panda": Model("franka_panda/panda.urdf",
                   stiffness=[600, 600, 600, 600, 250, 150, 50],
                   damping=[40, 40, 40, 30, 6, 4, 0.5],
                   initial=[0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8],
                   push_link="panda_link7"),
}


class Arm:
    """One arm in its own PyBullet physics server. Positions in rad, torques in Nm, MKS."""

    def __init__(self, model, initial, sim_step):
        self.model = model
        self.sim_step = sim_step
        self.client = pybullet.connect(pybullet.DIRECT)
        pybullet.setGravity(0.0, 0.0, -9.81, physicsClientId=self.client)
        pybullet.setTimeStep(sim_step, physicsClientId=self.client)
        self.body = pybullet.loadURDF(pybullet_data.getDataPath() + "/" + model.urdf,
                                      useFixedBase=True, physicsClientId=self.client)
        joints = [pybullet.getJointInfo(self.body, j, physicsClientId=self.client)
                  for j in range(pybullet.getNumJoints(self.body, physicsClientId=self.client))]
        self.link_names = [info[12].decode() for info in joints]
        # The movable joints (the inverse dynamics and the Jacobian take them all) and of them
        # the arm's, which are the first seven in both models.
        self.movable = [info[0] for info in joints if info[2] != pybullet.JOINT_FIXED]
        self.arm = self.movable[:NUM_JOINTS]
        self.fingers = self.movable[NUM_JOINTS:]
        self.lower = np.array([joints[j][8] for j in self.arm])
        self.upper = np.array([joints[j][9] for j in self.arm])
        self.effort_limit = np.array([joints[j][10] for j in self.arm])

        self.initial = np.array(initial, dtype=float)
        outside = np.flatnonzero((self.initial < self.lower) | (self.initial > self.upper))
        if outside.size:
            j = outside[0]
            raise ValueError(f"--initial: joint {j + 1} at {self.initial[j]:g} rad is outside "
                             f"the model's limits [{self.lower[j]:g}, {self.upper[j]:g}]")
        for j, q in zip(self.arm, self.initial):
            pybullet.resetJointState(self.body, j, q, 0.0, physicsClientId=self.client)
        # The default velocity motors off on the arm (the torques are ours); the fingers are held
        # where they start by a position motor within their own force limit.
        pybullet.setJointMotorControlArray(self.body, self.arm, pybullet.VELOCITY_CONTROL,
                                           forces=[0.0] * NUM_JOINTS,
                                           physicsClientId=self.client)
        if self.fingers:
            pybullet.setJointMotorControlArray(
                self.body, self.fingers, pybullet.POSITION_CONTROL,
                targetPositions=[self._state(j)[0] for j in self.fingers],
                forces=[joints[j][10] for j in self.fingers], physicsClientId=self.client)

        self.steps = 0  # sub-steps simulated: the robot's own clock
        self.target = self.initial.copy()  # what the controller drives to
        self.torque = np.zeros(NUM_JOINTS)  # the controller's torque of the last sub-step
        self.gravity = np.zeros(NUM_JOINTS)  # the model's own terms g(q, qdot) in it
        self.external = np.zeros(NUM_JOINTS)  # J^T F of the push plus what a hold absorbs
        self.push_force = None  # world-frame force [N] on push_link while set
        self.push_link = None
        self.hold_position = None  # the locked joint positions while held

    def _state(self, joint):
        return pybullet.getJointState(self.body, joint, physicsClientId=self.client)

    def position(self):
        return np.array([s[0] for s in pybullet.getJointStates(self.body, self.arm,
                                                               physicsClientId=self.client)])

    def velocity(self):
        return np.array([s[1] for s in pybullet.getJointStates(self.body, self.arm,
                                                               physicsClientId=self.client)])

    def link_index(self, name):
        if name not in self.link_names:
            raise ValueError(f"--push-link: '{name}' is not a link of {self.model.urdf} "
                             f"(links: {', '.join(self.link_names)})")
        return self.link_names.index(name)

    def set_push(self, force, link):
        self.push_force = None if force is None else np.array(force, dtype=float)
        self.push_link = link

    def set_hold(self, held):
        if held and self.hold_position is None:
            self.hold_position = self.position()
        elif not held:
            self.hold_position = None

    def _all_movable(self, arm_values):
        """Arm values extended with the fingers' current ones (the dynamics take every joint)."""
        return list(arm_values) + [self._state(j)[0] for j in self.fingers]

    def _push_torque(self, q):
        """J^T F: the push as the generalized force on the arm joints (the linear Jacobian of
        the link's centre of mass, where the force acts)."""
        zeros = [0.0] * len(self.movable)
        linear, _ = pybullet.calculateJacobian(self.body, self.push_link, [0.0, 0.0, 0.0],
                                               self._all_movable(q), zeros, zeros,
                                               physicsClientId=self.client)
        return np.array(linear)[:, :NUM_JOINTS].T @ self.push_force

    def step(self, duration):
        """Advances the physics by `duration` in fixed sub-steps of sim_step (at least one)."""
        steps = max(1, int(round(duration / self.sim_step)))
        for _ in range(steps):
            q = self.position()
            qdot = self.velocity()
            fingers_still = [0.0] * len(self.fingers)
            self.gravity = np.array(pybullet.calculateInverseDynamics(
                self.body, self._all_movable(q), list(qdot) + fingers_still,
                [0.0] * len(self.movable), physicsClientId=self.client))[:NUM_JOINTS]
            torque = (self.model.stiffness * (self.target - q) - self.model.damping * qdot
                      + self.gravity)
            self.torque = np.clip(torque, -self.effort_limit, self.effort_limit)
            external = np.zeros(NUM_JOINTS)
            if self.push_force is not None:
                external = self._push_torque(q)
                centre = pybullet.getLinkState(self.body, self.push_link,
                                               physicsClientId=self.client)[0]
                pybullet.applyExternalForce(self.body, self.push_link, list(self.push_force),
                                            centre, pybullet.WORLD_FRAME,
                                            physicsClientId=self.client)
            if self.hold_position is not None:
                # Locked: the obstacle takes whatever the motors and the push leave over
                # (at rest the arm's own terms are its weight, g(q, 0)).
                external = self.gravity - self.torque
                for j, q_held in zip(self.arm, self.hold_position):
                    pybullet.resetJointState(self.body, j, q_held, 0.0,
                                             physicsClientId=self.client)
            else:
                pybullet.setJointMotorControlArray(self.body, self.arm, pybullet.TORQUE_CONTROL,
                                                   forces=list(self.torque),
                                                   physicsClientId=self.client)
                pybullet.stepSimulation(physicsClientId=self.client)
            self.external = external
            self.steps += 1

    @property
    def time(self):
        """The simulated time [s]."""
        return self.steps * self.sim_step

    def render(self, path, width=480, height=360):
        """One frame from the software renderer (TinyRenderer, no display), as a PNG."""
        from PIL import Image  # only here: the simulation itself needs no imaging library

        view = pybullet.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[0.15, 0.0, 0.5], distance=1.6, yaw=50.0, pitch=-20.0,
            roll=0.0, upAxisIndex=2)
        projection = pybullet.computeProjectionMatrixFOV(fov=50.0, aspect=width / height,
                                                         nearVal=0.05, farVal=10.0)
        _, _, rgba, _, _ = pybullet.getCameraImage(width, height, view, projection,
                                                   renderer=pybullet.ER_TINY_RENDERER,
                                                   physicsClientId=self.client)
        pixels = np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))
        Image.fromarray(pixels[:, :, :3]).save(path)

    def close(self):
        pybullet.disconnect(physicsClientId=self.client)

/**
 * TypeScript client of urmotion's gRPC face (`proto/urmotion/v1/motion.proto`), on
 * @grpc/grpc-js. The message types are generated from the proto at build time
 * (`npm run generate`, @grpc/proto-loader's proto-loader-gen-types); the proto is loaded at run
 * time with the same options. Units are SI (m, rad, s); field names are the proto's.
 */
import * as path from "node:path";

import * as grpc from "@grpc/grpc-js";
import * as protoLoader from "@grpc/proto-loader";

import type { ProtoGrpcType } from "./generated/motion";
import type { JointMoveRequest } from "./generated/urmotion/v1/JointMoveRequest";
import type { MotionClient } from "./generated/urmotion/v1/Motion";
import type { MoveFeedback__Output } from "./generated/urmotion/v1/MoveFeedback";
import type { MoveRequest } from "./generated/urmotion/v1/MoveRequest";
import type { MoveStatus__Output } from "./generated/urmotion/v1/MoveStatus";
import type { Robot__Output } from "./generated/urmotion/v1/Robot";
import type { State__Output } from "./generated/urmotion/v1/State";
import type { StopResponse__Output } from "./generated/urmotion/v1/StopResponse";

export type { JointMoveRequest, MoveFeedback__Output, MoveRequest, MoveStatus__Output, Robot__Output, State__Output };

/** The proto in this repository, from `dist/src/`. */
export const DEFAULT_PROTO = path.resolve(__dirname, "..", "..", "..", "..", "proto", "urmotion", "v1", "motion.proto");

/** The options the types were generated with (package.json's `generate`). */
const LOADER_OPTIONS: protoLoader.Options = { keepCase: true, longs: Number, enums: String, defaults: true, oneofs: true };

/**
 * A refusal from the service: `code` is urmotion's stable code (`busy`, `invalid_request`,
 * `joint_limit`, ...), `detail` what to change, `status` the gRPC status.
 */
export class UrmotionError extends Error {
  constructor(
    readonly code: string,
    readonly detail: string,
    readonly status: grpc.status,
  ) {
    super(`${code}: ${detail}`);
    this.name = "UrmotionError";
  }

  static from(error: grpc.ServiceError): UrmotionError {
    const code = error.metadata?.get("urmotion-code")[0]?.toString() ?? grpc.status[error.code].toLowerCase();
    return new UrmotionError(code, error.details ?? error.message, error.code);
  }
}

function isServiceError(error: unknown): error is grpc.ServiceError {
  return typeof error === "object" && error !== null && "code" in error && "metadata" in error;
}

export interface ClientOptions {
  /** Path of motion.proto (default: this repository's). */
  protoPath?: string;
  /** Deadline of unary calls (ms, default 10 000). */
  deadlineMs?: number;
}

/** A connection to an urmotion server's gRPC port, for one robot. */
export class Client {
  private readonly stub: MotionClient;
  private readonly deadlineMs: number;

  constructor(
    readonly address = "127.0.0.1:50051",
    readonly robot = "ur10",
    options: ClientOptions = {},
  ) {
    const definition = protoLoader.loadSync(options.protoPath ?? DEFAULT_PROTO, LOADER_OPTIONS);
    const proto = grpc.loadPackageDefinition(definition) as unknown as ProtoGrpcType;
    this.stub = new proto.urmotion.v1.Motion(address, grpc.credentials.createInsecure());
    this.deadlineMs = options.deadlineMs ?? 10_000;
  }

  /** Closes the connection; open streams end. */
  close(): void {
    this.stub.close();
  }

  private unary<Req, Res>(
    call: (request: Req, options: grpc.CallOptions, callback: (e: grpc.ServiceError | null, r?: Res) => void) => unknown,
    request: Req,
  ): Promise<Res> {
    return new Promise((resolve, reject) => {
      call.call(this.stub, request, { deadline: Date.now() + this.deadlineMs }, (error, reply) => {
        if (error) reject(UrmotionError.from(error));
        else resolve(reply as Res);
      });
    });
  }

  private async *stream<T>(call: grpc.ClientReadableStream<T>): AsyncGenerator<T> {
    try {
      for await (const item of call) yield item as T;
    } catch (error) {
      if (isServiceError(error) && error.code !== grpc.status.CANCELLED) throw UrmotionError.from(error);
      if (!isServiceError(error)) throw error;
    } finally {
      call.cancel();
    }
  }

  /** Every robot the server holds. */
  async robots(): Promise<Robot__Output[]> {
    const reply = await this.unary(this.stub.ListRobots, {});
    return (reply as { robots: Robot__Output[] }).robots;
  }

  /** The latest state sample. */
  state(): Promise<State__Output> {
    return this.unary(this.stub.GetState, { robot_id: this.robot }) as Promise<State__Output>;
  }

  /** State samples at `rate` Hz until the loop breaks (which cancels the call). */
  streamState(rate = 25): AsyncGenerator<State__Output> {
    return this.stream(this.stub.StreamState({ robot_id: this.robot, rate }));
  }

  /**
   * A straight-line move of the TCP, streamed: `accepted`, `progress`..., `ended` (each item's
   * `kind` says which). A refusal throws UrmotionError from the first item, before anything
   * moves. Breaking out of the loop does not stop the move; call `stop()`.
   */
  move(request: Omit<MoveRequest, "robot_id">): AsyncGenerator<MoveFeedback__Output> {
    return this.stream(this.stub.Move({ ...request, robot_id: this.robot }));
  }

  /** A move in joint space, streamed as `move`. */
  jointMove(request: Omit<JointMoveRequest, "robot_id">): AsyncGenerator<MoveFeedback__Output> {
    return this.stream(this.stub.JointMove({ ...request, robot_id: this.robot }));
  }

  /** Runs `move` to its end and returns the ended move. */
  moveAndWait(request: Omit<MoveRequest, "robot_id">): Promise<MoveStatus__Output> {
    return ended(this.move(request));
  }

  /** Runs `jointMove` to its end and returns the ended move. */
  jointMoveAndWait(request: Omit<JointMoveRequest, "robot_id">): Promise<MoveStatus__Output> {
    return ended(this.jointMove(request));
  }

  /** Brings the arm to rest within 0.2 s and ends the current move as `stopped`. */
  stop(): Promise<StopResponse__Output> {
    return this.unary(this.stub.Stop, { robot_id: this.robot }) as Promise<StopResponse__Output>;
  }
}

async function ended(feedback: AsyncIterable<MoveFeedback__Output>): Promise<MoveStatus__Output> {
  let last: MoveStatus__Output | null | undefined;
  for await (const item of feedback) {
    if (item.kind === "ended") last = item.ended;
  }
  if (!last) throw new UrmotionError("unavailable", "the move's stream ended without its end", grpc.status.UNAVAILABLE);
  return last;
}
